// MappoLearner: the MAPPO update of TAG-MAPPO (paper Algorithm 1) and of the
// MLP-MAPPO baseline, which share everything but the critic.
//
// Per update: values of the whole rollout from the critic (denormalised),
// GAE with death masking (gae.h), then `epochs` passes over random
// minibatches of the alive agent-slots: PPO-clip actor loss with an entropy
// bonus, Huber value loss on normalised returns (value normalisation: a
// running mean/std of the returns, as in Yu et al.'s MAPPO; it keeps the
// Huber threshold meaningful when returns are in the hundreds), gradient-norm
// clipping, two Adam optimisers.  ROS permutes the TA-GAT critic's neighbour
// slots per sample in every minibatch (the critic is permutation-invariant,
// so this is documented as changing nothing but the draw); `ros_actor`
// permutes the present neighbour slots of the actor's observations, where
// the nearest-first order does matter to an MLP.  Samples whose action did
// not come from the policy (a late actor) give no loss but keep their place
// in the return chain.  Entropy coefficient and learning rates anneal
// linearly with the share of episodes done.
#ifndef SERVICES_LEARNER_MAPPO_MAPPO_H_
#define SERVICES_LEARNER_MAPPO_MAPPO_H_

#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "services/learner/nets/flat_adam.h"
#include "services/learner/mappo/mappo_config.h"
#include "services/learner/mappo/worker_lane.h"
#include "services/learner/mappo/rollout.h"
#include "common/policy.h"
#include "services/learner/nets/networks.h"

namespace tag::learn {



// Losses and attention diagnostics are means over the last epoch's
// minibatches; the rest are over the rollout's samples that acted.
struct UpdateStats {
  double policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0;
  double entropy_coef = 0, actor_lr = 0;
  int samples = 0, minibatches = 0;
  int late_samples = 0;  // alive but its action unusable (a late actor; async: stale): no loss
  // 1 - Var(return - V) / Var(return), V the critic's values before the update.
  double explained_variance = NAN;
  double explained_variance_after_failure = NAN;  // slots [f, f + 30) of a failure at f
  // The same against the discounted Monte Carlo return of the team reward
  // (sum over the rest of the episode, no bootstrap): unlike the GAE targets
  // it holds nothing of V itself.
  double explained_variance_mc = NAN;
  double explained_variance_mc_after_failure = NAN;
  double attention_entropy = NAN;   // TA-GAT: mean -sum alpha log alpha
  double present_neighbours = NAN;  // TA-GAT: mean number of nodes attended (the GBS included)
  double hover_share = 0;           // share of the actions that are hover
};

// 1 - Var(y - x) / Var(y) over the indices `idx` (NaN for fewer than 2 or a
// constant y).
double ExplainedVariance(const std::vector<float>& x, const std::vector<float>& y,
                         const std::vector<int64_t>& idx);

// The discounted Monte Carlo return of each agent-slot of a rollout
// [T * E * K]: G_t = r_t + gamma G_{t+1}, G_T = 0, of its environment's team
// reward (rewards [T * E]).
std::vector<float> MonteCarloReturns(int T, int E, int K, const std::vector<float>& rewards,
                                     double gamma);

// The slots [f, f + window) after a failure at f (an agent alive at f - 1 is
// dead at f), per environment: a [T * E] mask.
std::vector<uint8_t> AfterFailureSlots(int T, int E, int K, const std::vector<uint8_t>& alive,
                                       int window);

// ROS of an actor's input: shuffles the present neighbour slots (they come
// first, PolicyArch's layout) of `n` observations in place.
void ShuffleNeighbourSlots(float* obs, int n, int obs_dim, std::mt19937_64& rng);
// The same in two steps: the Fisher-Yates picks of one observation's
// shuffle appended to `picks`, then the shuffles of `n` observations done
// with them (`*next`, the first pick, moves past those used).
void DrawNeighbourSwaps(const float* obs, int obs_dim, std::mt19937_64& rng,
                        std::vector<int>* picks);
void ApplyNeighbourSwaps(float* obs, int n, int obs_dim, const int** next);

// Running mean and variance (Chan et al. parallel update).
struct RunningMeanStd {
  double mean = 0.0, var = 1.0, count = 1e-4;
  void Update(const std::vector<float>& x);
  double std() const;
};

// Running per-feature mean and variance of `dim`-wide rows (the same
// parallel update), and the rows normalised by them: (x - mean) / std,
// clipped to [-10, 10] as in common PPO input normalisation (a feature
// that has been constant so far has std 1e-4, not 0).
struct FeatureNorm {
  std::vector<double> mean, var;
  double count = 1e-4;
  explicit FeatureNorm(int dim = 0) : mean(dim, 0.0), var(dim, 1.0) {}
  int dim() const { return static_cast<int>(mean.size()); }
  // Rows i of `x` [n x dim] with use[i] != 0 (all if `use` is null).
  void Update(const float* x, int n, const uint8_t* use);
  void Apply(const float* x, int n, float* out) const;
};

// PPO-clip surrogate loss -mean(min(rho A, clip(rho, 1 - eps, 1 + eps) A)),
// rho = exp(new_log_prob - old_log_prob).
torch::Tensor PpoClipLoss(const torch::Tensor& new_log_prob, const torch::Tensor& old_log_prob,
                          const torch::Tensor& advantage, double clip);
// The critic's loss: the mean Huber loss of the values against the
// (normalised) returns, quadratic within `delta` and linear beyond (Table II: 2).
torch::Tensor ValueLoss(const torch::Tensor& value, const torch::Tensor& target, double delta);

// One minibatch's losses and attention diagnostics (summed over the last
// epoch's minibatches, then averaged into UpdateStats).
struct MinibatchStats {
  double policy_loss = 0, value_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0;
  double attention_entropy = 0, present_neighbours = 0;
  void Add(const MinibatchStats& o);
};

class MappoLearner {
 public:
  // ego_dim/slots/flat_dim describe the critic input (envsim CriticGraphLayout).
  // The actor's architecture follows cfg.actor (obs_dim and num_actions given).
  MappoLearner(const PpoConfig& cfg, int obs_dim, int num_actions, int ego_dim, int slots,
               int neighbour_dim, int flat_dim, uint64_t seed);
  ~MappoLearner();
  MappoLearner(const MappoLearner&) = delete;
  MappoLearner& operator=(const MappoLearner&) = delete;

  // One MAPPO update on `r`; `progress` in [0, 1] is the share of episodes done.
  UpdateStats Update(const Rollout& r, double progress);
  // The same update in two halves, for a caller with other work meanwhile
  // (the learner node: the next rollout).  BeginUpdate does all but the
  // critic's epochs and returns with the new policy; with the eigen engine
  // the critic's epochs run on the worker lane (update_threads = 2) or in
  // FinishUpdate (1).  FinishUpdate waits for them and adds the critic's
  // statistics (value loss, attention) to `st`.  `r` must stay unchanged
  // until FinishUpdate returns.  Update = BeginUpdate + FinishUpdate, bit
  // for bit: BeginUpdate makes every random draw of both halves, in the
  // order the update always made them.
  UpdateStats BeginUpdate(const Rollout& r, double progress);
  void FinishUpdate(UpdateStats* st);
  // Values (denormalised) of the T+1 critic rows of `r` [(T+1)*E*K].
  std::vector<float> Values(const Rollout& r);

  // The offline critic test (run/critic_test.h): the critic alone fitted to
  // given returns.  ObserveReturns feeds the value normaliser; FitCriticStep
  // is one optimiser step on rows `rows` of `r` against `returns` (per
  // agent-slot of `r`), the Huber loss of Update's critic; returns the loss.
  void ObserveReturns(const std::vector<float>& returns) { value_norm_.Update(returns); }
  double FitCriticStep(const Rollout& r, const std::vector<float>& returns, const int64_t* rows,
                       int len);

  PolicyWeights ExportPolicy() const { return actor_->Export(policy_version_); }
  uint64_t policy_version() const { return policy_version_; }
  const PpoConfig& config() const { return cfg_; }
  ActorNet& actor() { return actor_; }
  std::shared_ptr<CriticImpl> critic() { return critic_; }

  // Saves / restores networks, optimisers, value normaliser, policy version
  // and the RNG into an archive file (written to a temp file, then renamed).
  // Not between BeginUpdate and FinishUpdate (the critic is then learning).
  void Save(const std::string& path, const std::string& extra_key = "",
            const std::string& extra_value = "") const;
  std::string Load(const std::string& path, const std::string& extra_key = "");

 private:
  // The steps of Update, in order.
  std::vector<int64_t> LearningSamples(const Rollout& r, UpdateStats* st) const;
  void RecordDiagnostics(const Rollout& r, const std::vector<float>& values,
                         const std::vector<float>& ret, const std::vector<int64_t>& live,
                         UpdateStats* st) const;
  // Advantages normalised over the learning samples; value targets the
  // returns, normalised by the running statistics (updated first).
  void NormaliseAdvantagesAndTargets(const std::vector<int64_t>& live,
                                     const std::vector<float>& ret, std::vector<float>* adv,
                                     std::vector<float>* target);
  // Entropy coefficient and learning rates at `progress`.
  void ApplySchedules(double progress, UpdateStats* st);

  // The LibTorch engine's step: one optimiser step of actor and critic on
  // minibatch `rows`, the minibatch's statistics on the last epoch.
  struct TorchBatch {  // the rollout as tensors (the LibTorch engine)
    torch::Tensor obs, actions, old_log_probs, advantages, targets;
    CriticInput critic;
  };
  struct UpdateBatch {
    const Rollout& rollout;
    const std::vector<float>& adv;     // normalised, per sample
    const std::vector<float>& target;  // value targets, per sample
    double entropy_coef;
    const TorchBatch* torch;           // the LibTorch engine only
  };
  // `*swap` and `*perm` are where the minibatch's draws of DrawUpdate begin.
  MinibatchStats TorchStep(const UpdateBatch& batch, const int64_t* rows, int len,
                           bool last_epoch, const int** swap, const uint8_t** perm);
  std::vector<int64_t> perm_buf_;  // TorchStep's ROS permutations as int64, reused

  CriticInput Inputs(const Rollout& r, int row_begin, int rows) const;
  // The MLP critic's input rows of `r`: r.flat, or with critic_input_norm
  // its copy normalised by Values(r) with the statistics of then.
  const float* FlatRows(const Rollout& r) const;

  PpoConfig cfg_;
  ActorNet actor_{nullptr};
  std::shared_ptr<CriticImpl> critic_;
  std::unique_ptr<FlatAdam> actor_opt_, critic_opt_;
  RunningMeanStd value_norm_;
  FeatureNorm input_norm_;         // critic_input_norm: of the MLP critic's inputs
  std::vector<float> norm_flat_;   // the last Values' rollout, normalised
  uint64_t policy_version_ = 0;
  int slots_ = 0;
  mutable std::mt19937_64 rng_;
  // The random draws of an update, made first, for either engine (per epoch
  // the shuffle of the samples; per minibatch the actor's ROS swaps, then the
  // critic's ROS permutations): the eigen engine runs the actor's and the
  // critic's epochs apart, the libtorch engine both in one loop.
  struct Draws {
    std::vector<std::vector<int64_t>> order;  // per epoch: the samples, shuffled
    std::vector<int> actor_swaps;             // ros_actor: Fisher-Yates picks, in order
    std::vector<uint8_t> critic_perms;        // ROS: per epoch, per sample, its slot order
  };
  void DrawUpdate(const Rollout& r, std::vector<int64_t> live, Draws* d);
  // One optimiser step of the actor (critic) on minibatch `rows` of the
  // draws' epoch order; `*swap` (`perm`) is where its draws begin.
  MinibatchStats ActorStep(const Rollout& r, const int64_t* rows, int len,
                           const std::vector<float>& adv, double entropy_coef, const int** swap);
  MinibatchStats CriticStep(const Rollout& r, const int64_t* rows, int len, const uint8_t* perm);
  // The critic's epochs of the update BeginUpdate left pending.
  void RunCriticEpochs();
  void AwaitCritic();
  struct CriticJob {
    bool pending = false, on_lane = false;
    const Rollout* rollout = nullptr;
    std::vector<float> target;  // normalised value targets, per sample
    MinibatchStats sum;         // over the last epoch's minibatches
    int minibatches = 0;
    std::function<void()> run;  // RunCriticEpochs, for the lane
  };
  Draws draws_;
  CriticJob critic_job_;
  BackpropWorkspace actor_ws_, critic_ws_;
  std::unique_ptr<WorkerLane> lane_;  // update_threads == 2
  // The minibatch's rows, gathered for the eigen engine (the actor's, the critic's).
  std::vector<float> mb_obs_, mb_old_lp_, mb_adv_;
  std::vector<int64_t> mb_actions_;
  std::vector<float> mb_target_, mb_ego_, mb_nb_, mb_mask_, mb_flat_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_MAPPO_MAPPO_H_
