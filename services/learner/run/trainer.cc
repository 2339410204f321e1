#include "services/learner/run/trainer.h"

#include <chrono>
#include <sstream>

#include "common/action_choice.h"
#include "common/rollout/step_record.h"
#include "services/envsim/env/capture_state.h"
#include "services/envsim/env/vector_env.h"
#include "services/envsim/run/run_record.h"

namespace tag::learn {

struct Trainer::Impl {
  envsim::SimConfig sim;
  TrainerOptions opt;
  PpoConfig ppo;
  QmixConfig qmix;
};

Trainer::Trainer(const envsim::SimConfig& sim, const TrainerOptions& opt, const PpoConfig& ppo,
                 const QmixConfig& qmix)
    : impl_(new Impl{sim, opt, ppo, qmix}) {}
Trainer::~Trainer() = default;

Status Trainer::Run(const std::function<void(const TrainReport&)>& on_update) {
  const envsim::SimConfig& sim = impl_->sim;
  const TrainerOptions& opt = impl_->opt;
  if (opt.num_envs < 1) return Status::Error("num_envs must be at least 1");
  const int E = opt.num_envs;
  envsim::VectorEnv venv(sim, E, opt.seed);
  const rollout::EnvSpec spec = venv.spec();
  const int K = spec.num_agents, T = spec.episode_slots, obs_dim = spec.obs_dim;

  SessionOptions so;
  so.method = opt.method;
  so.scenario = sim.scenario;
  so.episodes = opt.episodes;
  so.seed = opt.seed;
  so.run_dir = opt.run_dir;
  so.checkpoint_every = opt.checkpoint_every;
  so.snapshots = opt.snapshots;
  so.num_envs = E;
  so.config_yaml = envsim::SimConfigToYaml(sim);
  so.config_yaml += "trainer:\n  method: " + opt.method + "\n  episodes: " +
                    std::to_string(opt.episodes) + "\n  num_envs: " + std::to_string(E) +
                    "\n  seed: " + std::to_string(opt.seed) + "\n";
  StatusOr<std::unique_ptr<LearnerSession>> opened = OpenSession(so, spec, impl_->ppo, impl_->qmix);
  if (!opened.ok()) return opened.status();
  LearnerSession& session = **opened;

  ActorPolicy policy(session.Policy());
  rollout::StepRecord rec;
  std::vector<int> actions(E * K);
  std::vector<float> agent_obs(static_cast<size_t>(E) * obs_dim),
      log_probs(static_cast<size_t>(E) * spec.num_actions);
  std::vector<envsim::StepResult> results;
  int updates_this_run = 0;
  while (session.episodes_done() < opt.episodes) {
    if (opt.stop_after_updates >= 0 && updates_this_run >= opt.stop_after_updates) break;
    if (opt.stop_at_episodes > 0 && session.episodes_done() >= opt.stop_at_episodes) {
      if (updates_this_run > 0)
        if (Status s = session.Checkpoint(); !s.ok()) return s;
      break;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const int64_t first = session.episodes_done();
    const MobilityPhase phase = PhaseForEpisode(first, sim.phase);
    venv.Reset(first, phase);
    session.BeginRollout();
    std::vector<envsim::EpisodeAccumulator> acc(E);
    const uint64_t behaviour_version = session.policy_version();
    const double epsilon = session.exploration_epsilon();
    const ChoiceMode mode = ChoiceModeFor(/*greedy=*/false, epsilon);
    for (int t = 0; t < T; ++t) {
      envsim::CaptureState(venv, rec);
      // Each agent's E observations as one batch, and each choice by the
      // actors' rule (common/action_choice.h): exactly what an actor process
      // computes for an envsim of E environments.
      for (int k = 0; k < K; ++k) {
        for (int e = 0; e < E; ++e)
          std::copy_n(&rec.obs[(static_cast<size_t>(e) * K + k) * obs_dim], obs_dim,
                      &agent_obs[static_cast<size_t>(e) * obs_dim]);
        policy.LogProbsBatch(agent_obs.data(), E, log_probs.data());
        for (int e = 0; e < E; ++e) {
          const size_t i = static_cast<size_t>(e) * K + k;
          if (!rec.alive[i]) continue;
          const float* lp = &log_probs[static_cast<size_t>(e) * spec.num_actions];
          const ActionChoice c =
              ChooseAction(policy, lp, mode, epsilon,
                           {opt.seed, static_cast<uint64_t>(first + e), static_cast<uint32_t>(t),
                            static_cast<uint32_t>(k)});
          rec.actions[i] = c.action;
          if (mode == ChoiceMode::kSample) rec.log_probs[i] = c.log_prob;
        }
      }
      for (int i = 0; i < E * K; ++i) actions[i] = rec.actions[i];
      venv.Step(actions, results);
      for (int e = 0; e < E; ++e) {
        rec.rewards[e] = static_cast<float>(results[e].metrics.reward);
        acc[e].Add(results[e]);
      }
      session.AddRow(t, 0, rec);
    }
    envsim::CaptureState(venv, rec);  // the bootstrap state
    session.AddRow(T, 0, rec);
    const double rollout_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    std::vector<rollout::EpisodeRow> rows;
    for (int e = 0; e < E; ++e) {
      rows.push_back(acc[e].Finish());
      rows.back().phase = PhaseName(phase);
    }
    StatusOr<TrainReport> rep = session.Update(std::move(rows), behaviour_version, rollout_s);
    if (!rep.ok()) return rep.status();
    policy = ActorPolicy(session.Policy());
    ++updates_this_run;
    if (on_update) on_update(*rep);
  }
  return Status::Ok();
}

}  // namespace tag::learn
