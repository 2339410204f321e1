#include "services/learner/nets/networks.h"

#include <dlfcn.h>
#include <malloc.h>

#include <cmath>

namespace tag::learn {

void UseOneThread() {
  // Tensors of a few hundred KB are allocated and freed every minibatch; above
  // glibc's default mmap threshold each one is a fresh mmap that page-faults.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  torch::set_num_threads(1);
  // Debian's LibTorch reaches OpenBLAS through the libblas.so.3 alternative,
  // so look the call up instead of linking it (absent with another BLAS).
  if (auto* set = reinterpret_cast<void (*)(int)>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads")))
    set(1);
}

ActorNetImpl::ActorNetImpl(const PolicyArch& arch) : arch_(arch) {
  // One Linear per blob layer (PolicyArch::LayerShapes), with a bias each:
  // a bias on W_k gets no gradient (the softmax cancels it), which is harmless.
  int l = 0;
  for (const auto& [out, in] : arch.LayerShapes())
    layers_.push_back(
        register_module("fc" + std::to_string(l++), torch::nn::Linear(in, out)));
  // A small last layer starts the policy near uniform (PPO practice).
  torch::NoGradGuard no_grad;
  layers_.back()->weight.mul_(0.01);
  layers_.back()->bias.zero_();
}

torch::Tensor ActorNetImpl::Outputs(const torch::Tensor& obs) {
  if (arch_.kind == PolicyArch::Kind::kAttention) return AttentionOutputs(obs);
  torch::Tensor x = obs;
  for (size_t l = 0; l < layers_.size(); ++l) {
    x = layers_[l]->forward(x);
    if (l + 1 < layers_.size()) x = torch::tanh(x);
  }
  return x;
}

torch::Tensor ActorNetImpl::AttentionOutputs(const torch::Tensor& obs) {
  // common/policy.h's attention actor; ActorPolicy::AttentionLogits is its
  // Eigen twin (a test holds them equal).
  using A = PolicyArch;
  const int64_t b = obs.size(0), od = obs.size(1), slots = arch_.neighbour_slots();
  const int64_t after = A::kNeighbourOffset + A::kNeighbourSize * slots;
  const torch::Tensor ego =
      torch::cat({obs.slice(1, 0, A::kNeighbourOffset), obs.slice(1, after, od)}, 1);
  const torch::Tensor nb =
      obs.slice(1, A::kNeighbourOffset, after).reshape({b, slots, A::kNeighbourSize});
  const torch::Tensor present = (nb.select(2, A::kNeighbourFeatures) > 0.5).to(torch::kFloat32);
  const torch::Tensor h_e = torch::tanh(layers_[0]->forward(ego));                         // [B, H]
  const torch::Tensor h_j =
      torch::tanh(layers_[1]->forward(nb.slice(2, 0, A::kNeighbourFeatures)));            // [B, S, H]
  const torch::Tensor q = layers_[2]->forward(h_e);                                        // [B, d]
  const torch::Tensor k = layers_[3]->forward(h_j);                                        // [B, S, d]
  torch::Tensor e = (k * q.unsqueeze(1)).sum(-1) / std::sqrt(static_cast<double>(arch_.dims[2]));
  e = e.masked_fill(present <= 0.5, -1e9);
  // Times the mask: a row with no neighbour present pools nothing.
  const torch::Tensor alpha = torch::softmax(e, -1) * present;                             // [B, S]
  const torch::Tensor c = (alpha.unsqueeze(-1) * layers_[4]->forward(h_j)).sum(1);         // [B, H]
  const torch::Tensor z = torch::tanh(layers_[5]->forward(torch::cat({h_e, c}, -1)));
  return layers_[6]->forward(z);
}

PolicyWeights ActorNetImpl::Export(uint64_t version) const {
  PolicyWeights w;
  w.arch = arch_;
  w.version = version;
  for (const auto& layer : layers_) {
    const torch::Tensor wt = layer->weight.detach().contiguous();
    const torch::Tensor bt = layer->bias.detach().contiguous();
    // torch is row-major [out, in]; Eigen's default is column-major.
    Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> m(
        wt.data_ptr<float>(), wt.size(0), wt.size(1));
    w.weight.emplace_back(m);
    w.bias.emplace_back(Eigen::Map<const Eigen::VectorXf>(bt.data_ptr<float>(), bt.size(0)));
  }
  return w;
}

void ActorNetImpl::Import(const PolicyWeights& w) {
  TORCH_CHECK(w.arch == arch_, "policy weights of ", w.arch.Name(), " do not fit ", arch_.Name());
  torch::NoGradGuard no_grad;
  for (size_t l = 0; l < layers_.size(); ++l) {
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm = w.weight[l];
    layers_[l]->weight.copy_(torch::from_blob(const_cast<float*>(rm.data()),
                                              {rm.rows(), rm.cols()}, torch::kFloat32));
    layers_[l]->bias.copy_(torch::from_blob(const_cast<float*>(w.bias[l].data()),
                                            {w.bias[l].size()}, torch::kFloat32));
  }
}

namespace {
// A Linear's weight, bias and their gradient buffers, read in place.
DenseParams DenseOf(const torch::nn::Linear& l) {
  DenseParams p;
  p.weight = l->weight.data_ptr<float>();
  p.weight_grad = l->weight.mutable_grad().data_ptr<float>();
  if (l->bias.defined()) {
    p.bias = l->bias.data_ptr<float>();
    p.bias_grad = l->bias.mutable_grad().data_ptr<float>();
  }
  p.out = static_cast<int>(l->weight.size(0));
  p.in = static_cast<int>(l->weight.size(1));
  return p;
}
}  // namespace

std::vector<DenseParams> ActorNetImpl::DenseLayers() const {
  std::vector<DenseParams> out;
  for (const auto& l : layers_) out.push_back(DenseOf(l));
  return out;
}

TagCriticParams TagCriticImpl::Params() const {
  TagCriticParams p;
  p.ego_enc = DenseOf(ego_enc_);
  p.neigh_enc = DenseOf(neigh_enc_);
  if (!o_.mean_pool) {
    p.w_q = DenseOf(w_q_);
    p.w_k = DenseOf(w_k_);
  }
  p.w_v = DenseOf(w_v_);
  if (o_.ego_skip) p.w_self = DenseOf(w_self_);
  p.head1 = DenseOf(head1_);
  p.head2 = DenseOf(head2_);
  p.ego_skip = o_.ego_skip;
  p.mean_pool = o_.mean_pool;
  return p;
}

std::vector<DenseParams> MlpCriticImpl::DenseLayers() const {
  return {DenseOf(l1_), DenseOf(l2_), DenseOf(l3_)};
}

CriticInput CriticInput::Index(const torch::Tensor& idx) const {
  CriticInput out;
  if (ego.defined()) out.ego = ego.index_select(0, idx);
  if (neighbours.defined()) out.neighbours = neighbours.index_select(0, idx);
  if (mask.defined()) out.mask = mask.index_select(0, idx);
  if (flat.defined()) out.flat = flat.index_select(0, idx);
  return out;
}

TagCriticImpl::TagCriticImpl(const TagCriticOptions& o) : o_(o) {
  ego_enc_ = register_module("ego_enc", torch::nn::Linear(o.ego_dim, o.hidden));
  neigh_enc_ = register_module("neigh_enc", torch::nn::Linear(o.neighbour_dim, o.hidden));
  // W_Q and W_K are plain matrices, as in the paper: a key bias would shift
  // every score of an ego equally, which the softmax cancels (no gradient).
  if (!o.mean_pool) {
    w_q_ = register_module(
        "w_q", torch::nn::Linear(torch::nn::LinearOptions(o.hidden, o.attn_dim).bias(false)));
    w_k_ = register_module(
        "w_k", torch::nn::Linear(torch::nn::LinearOptions(o.hidden, o.attn_dim).bias(false)));
  }
  w_v_ = register_module("w_v", torch::nn::Linear(o.hidden, o.hidden));
  if (o.ego_skip) w_self_ = register_module("w_self", torch::nn::Linear(o.hidden, o.hidden));
  head1_ = register_module("head1",
                           torch::nn::Linear((o.ego_skip ? 2 : 1) * o.hidden, o.hidden));
  head2_ = register_module("head2", torch::nn::Linear(o.hidden, 1));
}

torch::Tensor TagCriticImpl::Forward(const CriticInput& in, const torch::Tensor& perm) {
  torch::Tensor neighbours = in.neighbours;                               // [B, S, nd]
  torch::Tensor mask = in.mask;                                           // [B, S]
  if (perm.defined()) {
    // ROS: one permutation per sample for its neighbour features and mask.
    // The encoder is shared across slots, so permuting the raw inputs equals
    // permuting h_j, and costs one index_select with no gradient.
    const int64_t b = neighbours.size(0), s = neighbours.size(1);
    const torch::Tensor flat =
        (perm + torch::arange(b, perm.options()).unsqueeze(1) * s).reshape({-1});
    neighbours = neighbours.reshape({b * s, -1}).index_select(0, flat).view({b, s, -1});
    mask = mask.reshape({-1}).index_select(0, flat).view({b, s});
  }
  const torch::Tensor h_k = torch::relu(ego_enc_->forward(in.ego));      // [B, D]
  const torch::Tensor h_j = torch::relu(neigh_enc_->forward(neighbours)); // [B, S, D]
  torch::Tensor c;                                                        // [B, D]
  if (o_.mean_pool) {
    // W_V (mean of the present h_j) + b_V; the eigen engine's form too.
    const torch::Tensor present = (mask > 0.5).to(torch::kFloat32);
    const torch::Tensor alpha = present / present.sum(-1, true).clamp_min(1.0);
    last_attention_ = alpha.detach();
    last_mask_ = mask;
    c = w_v_->forward((alpha.unsqueeze(-1) * h_j).sum(1));
  } else {
    c = Attend(h_k, h_j, mask);
  }
  const torch::Tensor fused = o_.ego_skip ? torch::cat({w_self_->forward(h_k), c}, -1) : c;
  const torch::Tensor g = torch::relu(head1_->forward(fused));
  return head2_->forward(g).squeeze(-1);
}

torch::Tensor TagCriticImpl::Attend(const torch::Tensor& h_k, const torch::Tensor& h_j,
                                    const torch::Tensor& mask) {
  const torch::Tensor q = w_q_->forward(h_k);                             // [B, d]
  const torch::Tensor k = w_k_->forward(h_j);                             // [B, S, d]
  // q . k_j as multiply-and-sum: a batched matmul of [S, d] x [d, 1] blocks
  // is hundreds of tiny BLAS calls, many times slower here.
  torch::Tensor e = (k * q.unsqueeze(1)).sum(-1) /
                    std::sqrt(static_cast<double>(o_.attn_dim));          // [B, S]
  // Topology mask: absent or failed nodes get no weight.  A large negative
  // rather than -inf keeps an all-masked row (a failed ego) finite.
  e = e.masked_fill(mask <= 0.5, -1e9);
  const torch::Tensor alpha = torch::softmax(e, -1);
  last_attention_ = alpha.detach();
  last_mask_ = mask;
  return (alpha.unsqueeze(-1) * w_v_->forward(h_j)).sum(1);              // [B, D]
}

MlpCriticImpl::MlpCriticImpl(int flat_dim, int hidden) {
  l1_ = register_module("l1", torch::nn::Linear(flat_dim, hidden));
  l2_ = register_module("l2", torch::nn::Linear(hidden, hidden));
  l3_ = register_module("l3", torch::nn::Linear(hidden, 1));
}

torch::Tensor MlpCriticImpl::Forward(const CriticInput& in, const torch::Tensor&) {
  torch::Tensor x = torch::relu(l1_->forward(in.flat));
  x = torch::relu(l2_->forward(x));
  return l3_->forward(x).squeeze(-1);
}

}  // namespace tag::learn
