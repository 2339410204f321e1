// The TAG-MAPPO networks (paper section V), as LibTorch modules.
//
// ActorNet: the shared policy, the same architecture as the Eigen
// ActorPolicy the actors run (common/policy.h: the MLP obs -> 64 -> 64 -> 11,
// tanh, or the attention actor); weights move between them as a PolicyBlob.
//
// TagCritic, the TA-GAT critic: for agent k, the ego features x_k and the
// neighbour slots x_j (GBS and other UAVs, envsim's CriticGraphLayout) are
// encoded to h_k, h_j; scaled dot-product attention
//   e_kj = (W_Q h_k)^T (W_K h_j) / sqrt(d_attn),
// masked to the present neighbours (topology mask) and softmax-normalised,
// gives c_neigh = sum_j alpha_kj W_V h_j; the dual-path fusion with the ego
// skip connection is g_k = MLP_head([W_self h_k || c_neigh]) -> V_k
// (`ego_skip` false: MLP_head(c_neigh), the ablation).  `mean_pool`: the
// attention replaced by the plain mean over the present neighbours,
// c_neigh = W_V (sum_j m_j h_j / sum_j m_j) + b_V, with no W_Q and W_K
// (the attribution study's tag-mappo-mean; no neighbour present: b_V).
// Random Observation Shuffling permutes the neighbour slots (and their mask)
// per sample while the ego stays fixed.
//
// MlpCritic, the MLP-MAPPO baseline: a plain MLP over the concatenated
// global input (all agents' observations, zero for failed UAVs; the flat
// global state; the agent's one-hot id).
#ifndef SERVICES_LEARNER_NETS_NETWORKS_H_
#define SERVICES_LEARNER_NETS_NETWORKS_H_

#include <torch/torch.h>

#include "common/policy.h"
#include "services/learner/nets/eigen_backprop.h"

namespace tag::learn {

// One compute thread for LibTorch and for OpenBLAS: fastest at these sizes
// (measured on 2-core machines), and OpenBLAS's idle workers otherwise spin.
// Also keeps freed tensor memory in the heap (see the .cc).
void UseOneThread();

class ActorNetImpl : public torch::nn::Module {
 public:
  explicit ActorNetImpl(const PolicyArch& arch);
  // The last layer's outputs [B, A] for observations [B, obs_dim]: logits
  // for the policy, Q-values when QMIX uses the architecture as its agent net.
  torch::Tensor Outputs(const torch::Tensor& obs);
  // Log-probabilities [B, A].
  torch::Tensor LogProbs(const torch::Tensor& obs) { return torch::log_softmax(Outputs(obs), -1); }
  PolicyWeights Export(uint64_t version) const;
  void Import(const PolicyWeights& w);
  // The layers for eigen_backprop.h (their gradients must be defined).
  std::vector<DenseParams> DenseLayers() const;
  const PolicyArch& arch() const { return arch_; }

 private:
  torch::Tensor AttentionOutputs(const torch::Tensor& obs);

  PolicyArch arch_;
  std::vector<torch::nn::Linear> layers_;
};
TORCH_MODULE(ActorNet);

// A batch of critic inputs; the fields a critic does not use stay undefined.
struct CriticInput {
  torch::Tensor ego;         // [B, ego_dim]      (TagCritic)
  torch::Tensor neighbours;  // [B, S, 10]        (TagCritic)
  torch::Tensor mask;        // [B, S], 1 present (TagCritic)
  torch::Tensor flat;        // [B, flat_dim]     (MlpCritic)
  CriticInput Index(const torch::Tensor& idx) const;
};

class CriticImpl : public torch::nn::Module {
 public:
  // Values [B].  `shuffle`: apply Random Observation Shuffling with the
  // permutation `perm` [B, S] (TagCritic only; ignored by MlpCritic).
  virtual torch::Tensor Forward(const CriticInput& in, const torch::Tensor& perm) = 0;
  virtual ~CriticImpl() = default;
};

struct TagCriticOptions {
  int ego_dim = 0;
  int neighbour_dim = 10;
  int hidden = 64;      // D, width of h
  int attn_dim = 32;    // d_attn of queries and keys
  bool ego_skip = true; // fuse [W_self h_k || c_neigh]; false: c_neigh alone
  bool mean_pool = false;  // the mean of the present neighbours instead of attention
};

class TagCriticImpl : public CriticImpl {
 public:
  explicit TagCriticImpl(const TagCriticOptions& o);
  torch::Tensor Forward(const CriticInput& in, const torch::Tensor& perm) override;
  TagCriticParams Params() const;  // for eigen_backprop.h
  // Attention weights alpha [B, S] of the last Forward (tests, diagnostics;
  // with mean_pool the mask over the number present).
  const torch::Tensor& last_attention() const { return last_attention_; }
  // The topology mask [B, S] of the last Forward, after ROS.
  const torch::Tensor& last_mask() const { return last_mask_; }

 private:
  // The attention's c_neigh [B, D] (scaled dot-product, masked softmax).
  torch::Tensor Attend(const torch::Tensor& h_k, const torch::Tensor& h_j, const torch::Tensor& mask);

  TagCriticOptions o_;
  torch::nn::Linear ego_enc_{nullptr}, neigh_enc_{nullptr};
  torch::nn::Linear w_q_{nullptr}, w_k_{nullptr}, w_v_{nullptr}, w_self_{nullptr};
  torch::nn::Linear head1_{nullptr}, head2_{nullptr};
  torch::Tensor last_attention_, last_mask_;
};

class MlpCriticImpl : public CriticImpl {
 public:
  MlpCriticImpl(int flat_dim, int hidden = 64);
  torch::Tensor Forward(const CriticInput& in, const torch::Tensor& perm) override;
  std::vector<DenseParams> DenseLayers() const;  // for eigen_backprop.h

 private:
  torch::nn::Linear l1_{nullptr}, l2_{nullptr}, l3_{nullptr};
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_NETS_NETWORKS_H_
