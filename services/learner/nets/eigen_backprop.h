// Hand-written forward and backward passes of the networks' losses - the MLP
// and attention actors' PPO-clip loss with its entropy bonus, and the Huber
// value loss of the TA-GAT and MLP critics - on plain float buffers.
//
// Why: at these sizes (a minibatch of 256, layers of 64) LibTorch spent most
// of an update dispatching about a hundred small ops per minibatch and
// allocating their outputs (perf: libtorch_cpu 38 %, malloc and page faults
// 17 %, the matrix products 29 %).  Here the products go to the same BLAS
// (cblas_sgemm of the OpenBLAS that LibTorch loads; Eigen if there is none)
// and everything else is one pass over preallocated buffers.  The maths is
// the modules' (networks.h), term for term; only the order of float sums
// differs (a test holds the gradients to LibTorch autograd's).
//
// Parameters are those of the LibTorch modules, read and written in place:
// each layer is a row-major [out x in] weight and a bias (or none), with the
// gradient buffers FlatAdam keeps; the passes add to the gradients.
#ifndef SERVICES_LEARNER_NETS_EIGEN_BACKPROP_H_
#define SERVICES_LEARNER_NETS_EIGEN_BACKPROP_H_

#include <cstdint>
#include <vector>

namespace tag::learn {

struct DenseParams {
  const float* weight = nullptr;  // [out x in], row-major
  const float* bias = nullptr;    // [out], or nullptr: no bias
  float* weight_grad = nullptr;
  float* bias_grad = nullptr;
  int out = 0, in = 0;
};

// The buffers of one pass, grown on first use and reused.
struct BackpropWorkspace {
  std::vector<std::vector<float>> acts;
  std::vector<float> a, b, c, d;  // the MLPs' gradient ping-pong and logits
  // TA-GAT: forward values and their gradients.
  std::vector<float> h_k, h_j, q, u, alpha, hbar, cbar, self, fused, g, value;
  std::vector<float> dvalue, dg, dfused, dself, dc, dhbar, dh_k, dh_j, de, du, dq;
  // The attention actor's inputs split from the observation, and its extras.
  std::vector<float> ego, nb, present, alpha_sum, z, logits, dz;
};

struct ActorLossStats {
  double policy_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0;
};

// The MLP actor (tanh between layers, networks.h ActorNetImpl) on `rows`
// observations: loss = PPO-clip(new log-prob of `actions`, `old_log_probs`,
// `advantages`, clip) - entropy_coef * mean entropy; adds dloss/dparams.
ActorLossStats MlpActorPpoBackward(const std::vector<DenseParams>& layers, const float* obs,
                                   int rows, const int64_t* actions, const float* old_log_probs,
                                   const float* advantages, double clip, double entropy_coef,
                                   BackpropWorkspace* ws);

// The attention actor (common/policy.h, networks.h ActorNetImpl) with
// `slots` neighbour slots in its observation; `layers` in blob order: ego
// encoder, neighbour encoder, W_q, W_k, W_v, head, output.  The same loss.
// W_k's bias gets no gradient: the softmax cancels it (autograd's is rounding).
ActorLossStats AttentionActorPpoBackward(const std::vector<DenseParams>& layers, int slots,
                                         const float* obs, int rows, const int64_t* actions,
                                         const float* old_log_probs, const float* advantages,
                                         double clip, double entropy_coef, BackpropWorkspace* ws);

struct TagCriticParams {
  DenseParams ego_enc, neigh_enc, w_q, w_k, w_v, w_self, head1, head2;
  bool ego_skip = true;
  bool mean_pool = false;  // the mean of the present neighbours; w_q and w_k unused
};

struct CriticLossStats {
  double value_loss = 0;
  double attention_entropy = 0, present_neighbours = 0;  // TA-GAT only, means over rows
};

// TA-GAT critic (networks.h TagCriticImpl) on `rows` samples of `slots`
// neighbour slots: loss = Huber(V, target, delta), mean; adds dloss/dparams.
CriticLossStats TagCriticHuberBackward(const TagCriticParams& p, const float* ego,
                                       const float* neighbours, const float* mask, int rows,
                                       int slots, const float* target, double delta,
                                       BackpropWorkspace* ws);

// The MLP critic (ReLU between its three layers): the same loss.
CriticLossStats MlpCriticHuberBackward(const std::vector<DenseParams>& layers, const float* flat,
                                       int rows, const float* target, double delta,
                                       BackpropWorkspace* ws);

// Whether products go to a BLAS found in the process (else Eigen's own).
bool BackpropUsesBlas();

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_NETS_EIGEN_BACKPROP_H_
