// The shared actor policy as the UAVs run it, evaluated with Eigen so an
// actor process needs no LibTorch.  The learner trains the same architecture
// in LibTorch (services/learner/nets/networks.h) and ships its weights as a
// PolicyBlob.  Two architectures (PolicyArch::Kind), both categorical over
// the actions:
//  - mlp: tanh MLP over the whole observation (the paper's architecture
//    section; the default);
//  - attention: the paper's observation section, whose neighbour set "is
//    processed by attention".  A tanh encoder embeds the ego part of the
//    observation (self, GBS anchor, user cues) to h_e, a shared tanh encoder
//    embeds each neighbour slot [dp, v] to h_j; scaled dot-product attention
//    from h_e over the present slots (alpha_j = softmax_j(q . k_j / sqrt(d)),
//    q = W_q h_e, k_j = W_k h_j) pools c = sum_j alpha_j W_v h_j (0 with no
//    neighbour present), and a tanh head over [h_e || c] gives the logits.
//    It is invariant to the order of the neighbour slots by construction.
//
// PolicyBlob byte layout (little-endian):
//   "TAGW" | u32 format (1) | u64 policy version | u64 architecture fingerprint
//   | u32 layer count | per layer: u32 rows, u32 cols, rows*cols f32 (row-major,
//   out x in), rows f32 bias | u64 FNV-1a checksum of everything before it.
// Layers of an attention policy, in order: ego encoder, neighbour encoder,
// W_q, W_k, W_v, head, output (PolicyArch::LayerShapes).
//
//   StatusOr<PolicyWeights> w = DecodePolicyBlob(bytes, PolicyArch::Mlp(40, 11));
//   ActorPolicy policy(*w);
//   int a = policy.Sample(obs, rng, &log_prob);
#ifndef COMMON_POLICY_H_
#define COMMON_POLICY_H_

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "common/seeds.h"
#include "common/status.h"

namespace tag {

// A policy architecture.  mlp: layer widths, input first, {obs_dim, 64, 64,
// num_actions}; attention: {obs_dim, hidden, attention width d, num_actions}.
struct PolicyArch {
  enum class Kind { kMlp, kAttention };
  std::vector<int> dims;
  Kind kind = Kind::kMlp;

  // Where the neighbour slots sit in a local observation (the spec's "Local
  // observation": self (4), GBS anchor (3), then K_U - 1 slots of [dp (3),
  // v (3), present (1)], then the user cues (12)).
  static constexpr int kNeighbourOffset = 7;
  static constexpr int kNeighbourSize = 7;
  static constexpr int kNeighbourFeatures = 6;  // [dp, v]; the 7th is the present flag
  static constexpr int kNonNeighbourSize = 19;

  static PolicyArch Mlp(int obs_dim, int num_actions, int hidden = 64) {
    return {{obs_dim, hidden, hidden, num_actions}, Kind::kMlp};
  }
  static PolicyArch Attention(int obs_dim, int num_actions, int hidden = 64) {
    return {{obs_dim, hidden, std::max(4, hidden / 2), num_actions}, Kind::kAttention};
  }
  // "mlp" or "attention" (the --ppo actor / --policy-arch names).
  static StatusOr<PolicyArch> OfKind(const std::string& kind, int obs_dim, int num_actions,
                                     int hidden = 64);
  int obs_dim() const { return dims.front(); }
  int num_actions() const { return dims.back(); }
  int neighbour_slots() const { return (obs_dim() - kNonNeighbourSize) / kNeighbourSize; }
  // (rows = out, cols = in) of every layer, in blob order.
  std::vector<std::pair<int, int>> LayerShapes() const;
  std::string KindName() const;   // "mlp" or "attention"
  std::string Name() const;       // "mlp-tanh:40-64-64-11", "attention-tanh:40-64-32-11"
  uint64_t Fingerprint() const;   // FNV-1a of Name()
  bool operator==(const PolicyArch&) const = default;
};

struct PolicyWeights {
  PolicyArch arch;
  uint64_t version = 0;
  std::vector<Eigen::MatrixXf> weight;  // per layer, out x in
  std::vector<Eigen::VectorXf> bias;
};

std::string EncodePolicyBlob(const PolicyWeights& w);
// Refuses a blob that is truncated, corrupted (checksum), of another format,
// of another architecture than `expected` (naming the other kind when the
// blob is the other kind's policy of the same sizes), or that holds NaN or Inf.
StatusOr<PolicyWeights> DecodePolicyBlob(std::string_view bytes, const PolicyArch& expected);

// Decodes a policy trained on a fleet of any size for `expected`'s fleet:
// an attention policy's weights do not depend on the fleet size (one encoder
// for every neighbour slot, attention pooling any number of them), so its
// blob, which names the size it was trained at, flies any other size
// (zero-shot); an mlp policy's first layer is as wide as its fleet's
// observation, so at another size it is refused, saying so.  A blob of
// `expected`'s own size decodes as with DecodePolicyBlob.
StatusOr<PolicyWeights> DecodePolicyBlobAnyFleet(std::string_view bytes, const PolicyArch& expected);

class ActorPolicy {
 public:
  ActorPolicy() = default;
  explicit ActorPolicy(PolicyWeights w);

  const PolicyWeights& weights() const { return w_; }
  uint64_t version() const { return w_.version; }
  int obs_dim() const { return w_.arch.obs_dim(); }
  int num_actions() const { return w_.arch.num_actions(); }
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
  // (a row of LogProbsBatch); they draw from `rng` (any uniform random bit
  // generator: std::mt19937_64, ChoiceRandom) exactly as those do.
  template <class Urng>
  int SampleFrom(const float* log_probs, Urng& rng) const {
    return SampleAt(log_probs, std::uniform_real_distribution<double>(0.0, 1.0)(rng));
  }
  int GreedyFrom(const float* log_probs) const;
  template <class Urng>
  int EpsilonGreedyFrom(const float* log_probs, double epsilon, Urng& rng) const {
    if (std::uniform_real_distribution<double>(0.0, 1.0)(rng) < epsilon)
      return std::uniform_int_distribution<int>(0, num_actions() - 1)(rng);
    return GreedyFrom(log_probs);
  }

 private:
  // The action whose cumulative probability first exceeds u in [0, 1).
  int SampleAt(const float* log_probs, double u) const;
  // Logits of n observations into batch_a_ (num_actions x n).
  void MlpLogits(const float* obs, int n) const;
  void AttentionLogits(const float* obs, int n) const;

  PolicyWeights w_;
  // Activations, reused.
  mutable Eigen::MatrixXf batch_a_, batch_b_;
  mutable Eigen::MatrixXf ego_in_, neighbour_in_, h_ego_, h_neighbour_, query_, key_, value_,
      fused_;
  mutable std::vector<uint8_t> present_;
};

}  // namespace tag

#endif  // COMMON_POLICY_H_
