#include "services/learner/qmix_trainer.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "services/envsim/run_record.h"
#include "services/envsim/step_record.h"
#include "services/envsim/vector_env.h"
#include "services/learner/checkpoint_files.h"
#include "services/learner/qmix.h"

namespace tag::learn {

namespace fs = std::filesystem;

struct QmixTrainer::Impl {
  envsim::SimConfig sim;
  TrainerOptions opt;
  QmixConfig qmix;
};

QmixTrainer::QmixTrainer(const envsim::SimConfig& sim, const TrainerOptions& opt,
                         const QmixConfig& qmix)
    : impl_(new Impl{sim, opt, qmix}) {}
QmixTrainer::~QmixTrainer() = default;

Status QmixTrainer::Run(const std::function<void(const QmixReport&)>& on_iteration) {
  const envsim::SimConfig& sim = impl_->sim;
  const TrainerOptions& opt = impl_->opt;
  if (opt.method != "qmix") return Status::Error("QmixTrainer runs method qmix only");
  if (opt.run_dir.empty()) return Status::Error("a run folder is needed");
  if (opt.num_envs < 1) return Status::Error("num_envs must be at least 1");
  if (opt.num_envs > impl_->qmix.replay_episodes)
    return Status::Error("qmix.replay_episodes (" + std::to_string(impl_->qmix.replay_episodes) +
                         ") must hold at least one iteration's " + std::to_string(opt.num_envs) +
                         " episodes");
  UseOneThread();
  const int E = opt.num_envs;
  envsim::VectorEnv venv(sim, E, opt.seed);
  const envsim::EnvSpec spec = venv.spec();
  const int K = spec.num_agents, T = spec.episode_slots, obs_dim = spec.obs_dim;
  QmixLearner learner(impl_->qmix, K, obs_dim, spec.num_actions, spec.state_dim, T, opt.seed);

  // Resume from the newest readable checkpoint.
  const fs::path ckpt_dir = fs::path(opt.run_dir) / "checkpoints";
  int64_t episodes_done = 0, iteration = 0;
  double wall_offset = 0;
  bool resumed = false;
  for (const fs::path& p : CheckpointsNewestFirst(ckpt_dir)) {
    try {
      const auto j = nlohmann::json::parse(learner.Load(p.string(), "trainer"));
      episodes_done = j.at("episodes_done");
      iteration = j.at("update");
      wall_offset = j.at("wall_time_s");
      resumed = true;
      break;
    } catch (const std::exception&) {
      SetAsideCheckpoint(p);
    }
  }
  StatusOr<envsim::RunFolder> folder = envsim::RunFolder::Open(opt.run_dir, resumed);
  if (!folder.ok()) return folder.status();
  if (resumed) {
    if (Status s = folder->TruncateEpisodesFrom(episodes_done); !s.ok()) return s;
  } else {
    const std::string yaml = envsim::SimConfigToYaml(sim) + "# learner\n" +
                             QmixConfigYaml(impl_->qmix) + "trainer:\n  method: qmix\n  episodes: " +
                             std::to_string(opt.episodes) + "\n  num_envs: " + std::to_string(E) +
                             "\n  seed: " + std::to_string(opt.seed) + "\n";
    if (Status s = folder->WriteConfig(yaml); !s.ok()) return s;
  }
  const fs::path train_path = fs::path(opt.run_dir) / "train.csv";
  const bool header = !resumed || !fs::exists(train_path);
  std::ofstream train_csv(train_path, resumed ? std::ios::app : std::ios::trunc);
  if (!train_csv) return Status::Error("cannot write '" + train_path.string() + "'");
  if (header)
    train_csv << "update,episodes_done,policy_version,td_loss,q_tot,grad_norm,epsilon,"
                 "gradient_steps,replay_episodes,env_steps_per_s,wall_time_s\n";

  const auto start = std::chrono::steady_clock::now();
  auto wall = [&] {
    return wall_offset +
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  auto checkpoint = [&](bool final_one) -> Status {
    std::error_code ec;
    fs::create_directories(ckpt_dir, ec);
    const nlohmann::json j = {{"episodes_done", episodes_done},
                              {"update", iteration},
                              {"wall_time_s", wall()},
                              {"method", "qmix"}};
    const fs::path p = CheckpointPath(ckpt_dir, episodes_done);
    try {
      // A finished run is never resumed: its last checkpoint needs no replay.
      learner.Save(p.string(), "trainer", j.dump(), !final_one);
    } catch (const std::exception& e) {
      return Status::Error("cannot write checkpoint '" + p.string() + "': " + e.what());
    }
    KeepNewestCheckpoints(ckpt_dir, 2);  // each holds the replay buffer
    return WritePolicyFile(opt.run_dir, learner.ExportPolicy());
  };

  envsim::StepRecord rec;
  std::vector<int> actions(E * K);
  std::vector<envsim::StepResult> results;
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  std::uniform_int_distribution<int> any_action(0, spec.num_actions - 1);
  int iterations_this_run = 0;
  while (episodes_done < opt.episodes) {
    if (opt.stop_after_updates >= 0 && iterations_this_run >= opt.stop_after_updates) break;
    const auto t0 = std::chrono::steady_clock::now();
    const envsim::MobilityPhase phase = envsim::PhaseForEpisode(episodes_done, sim.phase);
    for (int e = 0; e < E; ++e)
      venv.env(e).Reset(envsim::EpisodeSeed(opt.seed, episodes_done + e), phase);
    const double epsilon = learner.Epsilon(static_cast<double>(episodes_done) / opt.episodes);
    const uint64_t behaviour_version = learner.policy_version();
    const MlpPolicy q_policy(learner.ExportPolicy());
    std::vector<envsim::EpisodeAccumulator> acc(E);
    learner.replay().BeginEpisodes(E);
    std::mt19937_64& rng = learner.rng();
    for (int t = 0; t < T; ++t) {
      envsim::CaptureState(venv, rec);
      for (int i = 0; i < E * K; ++i) {
        if (rec.alive[i]) {
          float unused_log_prob = 0;
          rec.actions[i] = coin(rng) < epsilon ? any_action(rng)
                                               : q_policy.Greedy(&rec.obs[i * obs_dim], &unused_log_prob);
        }
        actions[i] = rec.actions[i];
      }
      venv.Step(actions, results);
      for (int e = 0; e < E; ++e) {
        rec.rewards[e] = static_cast<float>(results[e].metrics.reward);
        acc[e].Add(results[e]);
      }
      learner.replay().AddRow(t, rec);
    }
    envsim::CaptureState(venv, rec);  // the last next-state
    learner.replay().AddRow(T, rec);
    const double rollout_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto t1 = std::chrono::steady_clock::now();
    const QmixStats st = learner.Train(impl_->qmix.gradient_steps);
    const double update_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    ++iteration;

    QmixReport rep;
    for (int e = 0; e < E; ++e) {
      envsim::EpisodeRow row = acc[e].Finish();
      row.episode = episodes_done + e;
      row.method = "qmix";
      row.scenario = sim.scenario;
      row.phase = envsim::PhaseName(phase);
      row.seed = opt.seed;
      row.policy_version = static_cast<int64_t>(behaviour_version);
      row.wall_time_s = wall();
      if (Status s = folder->AppendEpisode(row); !s.ok()) return s;
      rep.base.reward += row.reward / E;
      rep.base.coverage += row.coverage / E;
    }
    episodes_done += E;
    rep.base.episodes_done = episodes_done;
    rep.base.episodes_total = opt.episodes;
    rep.base.update = iteration;
    rep.base.policy_version = learner.policy_version();
    rep.base.rollout_s = rollout_s;
    rep.base.update_s = update_s;
    rep.base.seconds_per_episode = (rollout_s + update_s) / E;
    rep.base.env_steps_per_s = static_cast<double>(T) * E * K / (rollout_s + update_s);
    rep.base.wall_time_s = wall();
    rep.td_loss = st.loss;
    rep.q_tot = st.q_tot;
    rep.epsilon = epsilon;
    rep.gradient_steps = st.steps;
    rep.replay_episodes = learner.replay().episodes();
    train_csv << iteration << ',' << episodes_done << ',' << rep.base.policy_version << ','
              << st.loss << ',' << st.q_tot << ',' << st.grad_norm << ',' << epsilon << ','
              << st.steps << ',' << rep.replay_episodes << ',' << rep.base.env_steps_per_s << ','
              << rep.base.wall_time_s << '\n'
              << std::flush;
    const bool done = episodes_done >= opt.episodes;
    if (done || iteration % opt.checkpoint_every == 0)
      if (Status s = checkpoint(done); !s.ok()) return s;
    ++iterations_this_run;
    if (on_iteration) on_iteration(rep);
  }
  return Status::Ok();
}

}  // namespace tag::learn
