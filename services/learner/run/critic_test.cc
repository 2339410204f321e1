#include "services/learner/run/critic_test.h"

#include <algorithm>
#include <limits>
#include <random>

#include "common/action_choice.h"
#include "common/rollout/step_record.h"
#include "services/envsim/env/capture_state.h"
#include "services/envsim/env/vector_env.h"
#include "services/envsim/run/controllers.h"
#include "services/learner/mappo/mappo.h"
#include "services/learner/mappo/rollout.h"

namespace tag::learn {

namespace {

struct CriticKind {
  std::string name;  // as the command line gave it: tag, mlp, mlp-w<width>
  CriticArch critic = CriticArch::kTag;
  int hidden = 64;
};

StatusOr<CriticKind> ParseCritic(const std::string& s, int default_hidden) {
  if (s == "tag") return CriticKind{s, CriticArch::kTag, default_hidden};
  if (s == "mlp") return CriticKind{s, CriticArch::kMlp, default_hidden};
  if (s.rfind("mlp-w", 0) == 0) {
    try {
      const int w = std::stoi(s.substr(5));
      if (w >= 4 && w <= 4096) return CriticKind{s, CriticArch::kMlp, w};
    } catch (const std::exception&) {
    }
  }
  return Status::Error("critic '" + s + "' is not tag, mlp or mlp-w<width 4..4096>");
}

// The episodes, as each critic's rollouts (the same slots for every critic).
struct Collected {
  rollout::EnvSpec spec;
  std::vector<std::vector<Rollout>> by_critic;  // [critic][iteration]
};

Status Collect(const envsim::SimConfig& sim, const CriticTestOptions& opt,
               const std::vector<CriticKind>& kinds, Collected* out) {
  const int E = opt.num_envs;
  envsim::VectorEnv venv(sim, E, opt.seed);
  const rollout::EnvSpec spec = venv.spec();
  out->spec = spec;
  const int K = spec.num_agents, T = spec.episode_slots;
  StatusOr<PolicyWeights> w = envsim::ReadPolicyFile(opt.policy_file, spec, opt.policy_arch);
  if (!w.ok()) return w.status();
  const ActorPolicy policy(*w);
  std::vector<RolloutBuilder> builders;
  for (const CriticKind& k : kinds)
    builders.emplace_back(k.critic, T, E, K, spec.obs_dim, spec.state_dim);
  out->by_critic.assign(kinds.size(), {});
  rollout::StepRecord rec;
  std::vector<int> actions(E * K);
  std::vector<float> log_probs(static_cast<size_t>(E) * K * spec.num_actions);
  std::vector<envsim::StepResult> results;
  const int iterations = (opt.episodes + E - 1) / E;
  for (int it = 0; it < iterations; ++it) {
    const int64_t first = static_cast<int64_t>(it) * E;
    venv.Reset(first, MobilityPhase::kStandard);
    for (auto& b : builders) b.Reset();
    for (int t = 0; t < T; ++t) {
      envsim::CaptureState(venv, rec);
      policy.LogProbsBatch(rec.obs.data(), E * K, log_probs.data());
      for (int i = 0; i < E * K; ++i) {
        if (!rec.alive[i]) continue;
        const ActionChoice c = ChooseAction(
            policy, &log_probs[static_cast<size_t>(i) * spec.num_actions], ChoiceMode::kSample,
            0.0, {opt.seed, static_cast<uint64_t>(first + i / K), static_cast<uint32_t>(t),
                  static_cast<uint32_t>(i % K)});
        rec.actions[i] = c.action;
        rec.log_probs[i] = c.log_prob;
      }
      for (int i = 0; i < E * K; ++i) actions[i] = rec.actions[i];
      venv.Step(actions, results);
      for (int e = 0; e < E; ++e) rec.rewards[e] = static_cast<float>(results[e].metrics.reward);
      for (auto& b : builders) b.AddRow(t, 0, rec);
    }
    envsim::CaptureState(venv, rec);
    for (size_t k = 0; k < builders.size(); ++k) {
      builders[k].AddRow(T, 0, rec);
      out->by_critic[k].push_back(builders[k].rollout());
    }
  }
  return Status::Ok();
}

std::vector<int64_t> Acted(const Rollout& r) {
  std::vector<int64_t> live;
  for (int64_t i = 0; i < static_cast<int64_t>(r.T) * r.E * r.K; ++i)
    if (r.acted[i]) live.push_back(i);
  return live;
}

// Explained variance of the critic on iterations [from, to): overall and
// over the 30 slots after a failure, with the sample counts.
struct Score {
  double ev = 0, ev_after_failure = 0;
  int64_t samples = 0, samples_after_failure = 0;
};

Score ScoreCritic(MappoLearner& learner, const std::vector<Rollout>& rollouts,
                  const std::vector<std::vector<float>>& returns,
                  const std::vector<std::vector<int64_t>>& live, int from, int to) {
  std::vector<float> values_all, returns_all;
  std::vector<int64_t> idx_all, idx_after;
  for (int it = from; it < to; ++it) {
    const Rollout& r = rollouts[it];
    const std::vector<float> v = learner.Values(r);
    const std::vector<uint8_t> after = AfterFailureSlots(r.T, r.E, r.K, r.alive, 30);
    for (int64_t i : live[it]) {
      const int64_t j = static_cast<int64_t>(values_all.size());
      values_all.push_back(v[i]);
      returns_all.push_back(returns[it][i]);
      idx_all.push_back(j);
      if (after[i / r.K]) idx_after.push_back(j);
    }
  }
  Score s;
  s.ev = ExplainedVariance(values_all, returns_all, idx_all);
  s.ev_after_failure = ExplainedVariance(values_all, returns_all, idx_after);
  s.samples = static_cast<int64_t>(idx_all.size());
  s.samples_after_failure = static_cast<int64_t>(idx_after.size());
  return s;
}

// The critic's parameters and buffers, copied (the best check's, restored
// for the test).
std::vector<torch::Tensor> CopyCritic(CriticImpl& critic) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> copy;
  for (const torch::Tensor& p : critic.parameters()) copy.push_back(p.detach().clone());
  for (const torch::Tensor& b : critic.buffers()) copy.push_back(b.detach().clone());
  return copy;
}

void RestoreCritic(CriticImpl& critic, const std::vector<torch::Tensor>& copy) {
  torch::NoGradGuard no_grad;
  size_t i = 0;
  for (torch::Tensor& p : critic.parameters()) p.copy_(copy[i++]);
  for (torch::Tensor& b : critic.buffers()) b.copy_(copy[i++]);
}

}  // namespace

StatusOr<std::vector<CriticTestResult>> RunCriticTest(const envsim::SimConfig& sim,
                                                      const CriticTestOptions& opt,
                                                      const PpoConfig& ppo) {
  if (opt.num_envs < 1 || opt.episodes < 2 * opt.num_envs)
    return Status::Error("critic test: needs at least two iterations of episodes");
  if (!(opt.held_out > 0 && opt.held_out < 1))
    return Status::Error("critic test: held_out must lie in (0, 1)");
  if (!(opt.validation >= 0 && opt.validation < 1))
    return Status::Error("critic test: validation must lie in [0, 1)");
  if (opt.validation > 0 && (opt.check_every < 1 || opt.patience < 1))
    return Status::Error("critic test: check_every and patience must be at least 1");
  std::vector<CriticKind> kinds;
  for (const std::string& c : opt.critics) {
    StatusOr<CriticKind> k = ParseCritic(c, ppo.critic_hidden);
    if (!k.ok()) return k.status();
    kinds.push_back(*k);
  }
  Collected data;
  if (Status s = Collect(sim, opt, kinds, &data); !s.ok()) return s;
  const int iterations = static_cast<int>(data.by_critic[0].size());
  const int n_test = std::max(1, static_cast<int>(iterations * opt.held_out + 0.5));
  const int n_train = iterations - n_test;
  const int n_val = opt.validation > 0
                        ? std::max(1, static_cast<int>(n_train * opt.validation + 0.5))
                        : 0;
  const int n_fit = n_train - n_val;  // iterations [0, n_fit) fit, [n_fit, n_train) validate
  if (n_fit < 1) return Status::Error("critic test: no iteration left for fitting");

  std::vector<CriticTestResult> out;
  for (size_t c = 0; c < kinds.size(); ++c) {
    const std::vector<Rollout>& rollouts = data.by_critic[c];
    const rollout::EnvSpec& spec = data.spec;
    const int K = spec.num_agents;
    PpoConfig cfg = ppo;
    cfg.critic = kinds[c].critic;
    cfg.critic_hidden = kinds[c].hidden;
    cfg.engine = UpdateEngine::kLibTorch;
    MappoLearner learner(cfg, spec.obs_dim, spec.num_actions, EgoDim(K, spec.obs_dim, spec.state_dim),
                         rollout::CriticGraphLayout::Slots(K), rollout::CriticGraphLayout::kNeighbourDim,
                         FlatDim(K, spec.obs_dim, spec.state_dim), opt.seed);
    std::vector<std::vector<float>> returns;
    std::vector<std::vector<int64_t>> live;
    std::vector<float> train_returns;
    CriticTestResult res;
    res.critic = kinds[c].name;
    res.critic_hidden = kinds[c].hidden;
    for (int it = 0; it < iterations; ++it) {
      const Rollout& r = rollouts[it];
      returns.push_back(MonteCarloReturns(r.T, r.E, r.K, r.rewards, cfg.gamma));
      live.push_back(Acted(r));
      if (it < n_fit) {
        for (int64_t i : live.back()) train_returns.push_back(returns.back()[i]);
        res.train_samples += static_cast<int64_t>(live.back().size());
      } else if (it < n_train) {
        res.validation_samples += static_cast<int64_t>(live.back().size());
      }
    }
    learner.ObserveReturns(train_returns);
    std::mt19937_64 rng(opt.seed * 7919 + c);
    std::vector<int64_t> batch(opt.minibatch);
    std::vector<double> losses;  // every step's, for the loss up to the tested critic
    double best_validation = -std::numeric_limits<double>::infinity();
    std::vector<torch::Tensor> best;
    int checks_without_better = 0;
    for (int step = 0; step < opt.steps; ++step) {
      const int it = std::uniform_int_distribution<int>(0, n_fit - 1)(rng);
      const std::vector<int64_t>& rows = live[it];
      std::uniform_int_distribution<size_t> pick(0, rows.size() - 1);
      for (int64_t& b : batch) b = rows[pick(rng)];
      losses.push_back(learner.FitCriticStep(rollouts[it], returns[it], batch.data(),
                                             static_cast<int>(batch.size())));
      res.steps_run = step + 1;
      if (n_val == 0 || (res.steps_run % opt.check_every != 0 && res.steps_run != opt.steps))
        continue;
      const double v = ScoreCritic(learner, rollouts, returns, live, n_fit, n_train).ev;
      if (v > best_validation) {
        best_validation = v;
        best = CopyCritic(*learner.critic());
        res.steps = res.steps_run;
        checks_without_better = 0;
      } else if (++checks_without_better >= opt.patience) {
        break;
      }
    }
    if (n_val > 0 && best.empty())  // no check scored a number: the validation share holds no sample
      return Status::Error("critic test: the validation iterations hold no sample to score");
    if (n_val > 0) {
      RestoreCritic(*learner.critic(), best);
      res.validation_explained_variance = best_validation;
    } else {
      res.steps = res.steps_run;
    }
    const int tail = std::min(100, res.steps);
    for (int i = res.steps - tail; i < res.steps; ++i) res.final_train_loss += losses[i] / tail;
    const Score test = ScoreCritic(learner, rollouts, returns, live, n_train, iterations);
    res.explained_variance = test.ev;
    res.explained_variance_after_failure = test.ev_after_failure;
    res.test_samples = test.samples;
    res.test_samples_after_failure = test.samples_after_failure;
    out.push_back(res);
  }
  return out;
}

}  // namespace tag::learn
