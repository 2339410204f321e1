// QMIX (Rashid et al. 2018), the value-based baseline of the paper's study.
//
// Agents share one Q-network over their local observations (the actor's
// architecture, obs -> 64 -> 64 -> 11 tanh, so its weights ship as a
// PolicyBlob and an actor's greedy action is the argmax Q).  The mixing
// network turns the agents' chosen Q-values into Q_tot with weights made by
// hypernetworks from the global state; taking their absolute value keeps
// dQ_tot/dQ_k >= 0 (monotonic), so each agent's argmax is the joint argmax.
//
// Failed agents: the paper's QMIX breaks when a UAV fails because its mixer
// has a fixed input width.  Ours keeps the width and masks: a failed agent's
// Q-value is multiplied by its alive flag (0) before mixing, so Q_tot and the
// gradients do not depend on it, in the TD target as in the estimate.
//
// Learning: an episode replay buffer, uniform transitions, double-Q targets
// from Polyak-averaged target networks, MSE TD loss, Adam, gradient clip,
// epsilon-greedy exploration annealed over a share of the run.
#ifndef SERVICES_LEARNER_QMIX_QMIX_H_
#define SERVICES_LEARNER_QMIX_QMIX_H_

#include <torch/torch.h>

#include <cstdint>
#include <random>
#include <string>

#include "common/policy.h"
#include "common/rollout/step_record.h"
#include "services/learner/nets/flat_adam.h"
#include "services/learner/nets/networks.h"
#include "services/learner/qmix/qmix_config.h"

namespace tag::learn {

class QmixMixerImpl : public torch::nn::Module {
 public:
  QmixMixerImpl(int num_agents, int state_dim, int embed, int hypernet_hidden);
  // Q_tot [B] from the agents' Q-values q [B, K]; agents whose alive [B, K]
  // is 0 are left out.  state: [B, state_dim].
  torch::Tensor forward(const torch::Tensor& q, const torch::Tensor& alive,
                        const torch::Tensor& state);
  // The first mixing layer's weights [B, K, embed] (non-negative).
  torch::Tensor FirstLayerWeights(const torch::Tensor& state);
  // The second mixing layer's weights [B, embed] (non-negative).
  torch::Tensor SecondLayerWeights(const torch::Tensor& state);

 private:
  int num_agents_, embed_;
  torch::nn::Linear hyper_w1_{nullptr}, hyper_b1_{nullptr}, hyper_w2_{nullptr};
  torch::nn::Linear hyper_b2_hidden_{nullptr}, hyper_b2_out_{nullptr};
};
TORCH_MODULE(QmixMixer);

// A batch of transitions: everything at slot t, and the state at t + 1.
struct TransitionBatch {
  torch::Tensor obs, next_obs;      // [B, K, obs_dim]
  torch::Tensor state, next_state;  // [B, state_dim]
  torch::Tensor alive, next_alive;  // [B, K], 1 alive
  torch::Tensor actions;            // [B, K] int64
  torch::Tensor reward;             // [B]
};

// Whole episodes of T slots (T + 1 states each), the oldest overwritten first.
class EpisodeReplay {
 public:
  EpisodeReplay(int capacity_episodes, int slots, int num_agents, int obs_dim, int state_dim);

  // Starts `count` new episodes; AddRow then fills them.
  void BeginEpisodes(int count);
  // Row t (0..T) of the episodes begun last, for environments first_env ..
  // first_env + rec.num_envs - 1 (an envsim's share): observations, state
  // and alive flags; for t < T also the actions taken and the slot's reward.
  // The episodes count once every one of them has its row T.
  void AddRow(int t, int first_env, const rollout::StepRecord& rec);
  int episodes() const { return stored_; }
  int capacity() const { return capacity_; }
  TransitionBatch Sample(int batch, std::mt19937_64& rng) const;

  void Save(torch::serialize::OutputArchive& ar) const;
  void Load(torch::serialize::InputArchive& ar);

 private:
  int capacity_, T_, K_, obs_dim_, state_dim_;
  int next_ = 0, stored_ = 0;      // ring position, complete episodes held
  std::vector<int> open_;          // buffer episodes of the current BeginEpisodes
  int completed_ = 0;              // of them, how many have their row T
  torch::Tensor obs_, state_, alive_, actions_, reward_;  // rows: episode * (T+1) + t
};

struct QmixStats {
  double loss = 0, q_tot = 0, grad_norm = 0;  // means over the gradient steps
  int steps = 0;
};

class QmixLearner {
 public:
  QmixLearner(const QmixConfig& cfg, int num_agents, int obs_dim, int num_actions, int state_dim,
              int slots, uint64_t seed);

  // `steps` gradient steps on the replay (none while it holds fewer than
  // warmup_episodes); a step taken makes a new policy version.
  QmixStats Train(int steps);
  // TD loss of one batch (the value minimised by Train).
  torch::Tensor Loss(const TransitionBatch& b, double* q_tot_mean = nullptr);
  // Exploration epsilon after a share `progress` of the run.
  double Epsilon(double progress) const;

  PolicyWeights ExportPolicy() const { return agent_->Export(policy_version_); }
  uint64_t policy_version() const { return policy_version_; }
  EpisodeReplay& replay() { return replay_; }
  QmixMixer& mixer() { return mixer_; }
  ActorNet& agent() { return agent_; }
  const QmixConfig& config() const { return cfg_; }

  // Networks, targets, optimiser, version, RNG and (with `with_replay`) the
  // replay buffer, written to a temp file and renamed into place.
  void Save(const std::string& path, const std::string& extra_key, const std::string& extra_value,
            bool with_replay) const;
  // Returns the extra value; the replay is restored when the file holds it.
  std::string Load(const std::string& path, const std::string& extra_key);

 private:
  void UpdateTargets();

  QmixConfig cfg_;
  int K_, obs_dim_, num_actions_;
  ActorNet agent_{nullptr}, target_agent_{nullptr};
  QmixMixer mixer_{nullptr}, target_mixer_{nullptr};
  std::unique_ptr<FlatAdam> opt_;
  EpisodeReplay replay_;
  uint64_t policy_version_ = 0;
  std::mt19937_64 rng_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_QMIX_QMIX_H_
