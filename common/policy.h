// The shared actor policy as the UAVs run it: an MLP (tanh hidden layers,
// categorical over the actions), evaluated with Eigen so an actor process
// needs no LibTorch.  The learner trains the same architecture in LibTorch
// (services/learner/actor_net.h) and ships its weights as a PolicyBlob.
//
// PolicyBlob byte layout (little-endian):
//   "TAGW" | u32 format (1) | u64 policy version | u64 architecture fingerprint
//   | u32 layer count | per layer: u32 rows, u32 cols, rows*cols f32 (row-major,
//   out x in), rows f32 bias | u64 FNV-1a checksum of everything before it.
//
//   StatusOr<PolicyWeights> w = DecodePolicyBlob(bytes, MlpArch::Actor(40, 11));
//   MlpPolicy policy(*w);
//   int a = policy.Sample(obs, rng, &log_prob);
#ifndef COMMON_POLICY_H_
#define COMMON_POLICY_H_

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace tag {

// Layer widths, input first: {obs_dim, 64, 64, num_actions}.
struct MlpArch {
  std::vector<int> dims;
  static MlpArch Actor(int obs_dim, int num_actions, int hidden = 64) {
    return {{obs_dim, hidden, hidden, num_actions}};
  }
  std::string Name() const;       // "mlp-tanh:40-64-64-11"
  uint64_t Fingerprint() const;   // FNV-1a of Name()
  bool operator==(const MlpArch&) const = default;
};

struct PolicyWeights {
  MlpArch arch;
  uint64_t version = 0;
  std::vector<Eigen::MatrixXf> weight;  // per layer, out x in
  std::vector<Eigen::VectorXf> bias;
};

std::string EncodePolicyBlob(const PolicyWeights& w);
// Refuses a blob that is truncated, corrupted (checksum), of another format,
// of another architecture than `expected`, or that holds NaN or Inf.
StatusOr<PolicyWeights> DecodePolicyBlob(std::string_view bytes, const MlpArch& expected);

class MlpPolicy {
 public:
  MlpPolicy() = default;
  explicit MlpPolicy(PolicyWeights w);

  const PolicyWeights& weights() const { return w_; }
  uint64_t version() const { return w_.version; }
  int obs_dim() const { return w_.arch.dims.front(); }
  int num_actions() const { return w_.arch.dims.back(); }
  bool empty() const { return w_.weight.empty(); }

  // Log-probabilities of every action for one observation.
  void LogProbs(const float* obs, float* log_probs) const;
  // The same for `n` observations at once: `obs` holds n rows of obs_dim,
  // `log_probs` gets n rows of num_actions.  One matrix product per layer
  // instead of n matrix-vector products: an actor answers E environments.
  void LogProbsBatch(const float* obs, int n, float* log_probs) const;
  // Samples an action; writes its log-probability.
  int Sample(const float* obs, std::mt19937_64& rng, float* log_prob) const;
  // The most probable action (evaluation); writes its log-probability.
  int Greedy(const float* obs, float* log_prob) const;
  // Epsilon-greedy (QMIX's exploration, whose outputs are Q-values): a
  // uniform action with probability `epsilon`, else the greedy one.
  int EpsilonGreedy(const float* obs, double epsilon, std::mt19937_64& rng) const;

  // The three choices above, made from one observation's log-probabilities
  // (a row of LogProbsBatch); they draw from `rng` exactly as those do.
  int SampleFrom(const float* log_probs, std::mt19937_64& rng) const;
  int GreedyFrom(const float* log_probs) const;
  int EpsilonGreedyFrom(const float* log_probs, double epsilon, std::mt19937_64& rng) const;

 private:
  PolicyWeights w_;
  mutable Eigen::VectorXf a_, b_;  // activations, reused
  mutable Eigen::MatrixXf batch_a_, batch_b_;
};

}  // namespace tag

#endif  // COMMON_POLICY_H_
