// FlatAdam: Adam (Kingma & Ba 2015; the update of torch::optim::Adam with
// its defaults, no weight decay) over a module's parameters kept in one
// contiguous buffer, with their gradients as views of one flat gradient
// buffer.  A step and the gradient-norm clip are then a dozen tensor ops in
// all, instead of about ten per parameter tensor, which was most of a
// minibatch step for these small networks (learner_benchmark).
//
//   FlatAdam opt(net->parameters(), 1e-4);
//   opt.ZeroGrad(); loss.backward(); opt.ClipGradNorm(10.0); opt.Step();
//
// After the parameters are replaced (Module::load), call Rebind().
#ifndef SERVICES_LEARNER_NETS_FLAT_ADAM_H_
#define SERVICES_LEARNER_NETS_FLAT_ADAM_H_

#include <torch/torch.h>

#include <vector>

namespace tag::learn {

class FlatAdam {
 public:
  FlatAdam(std::vector<torch::Tensor> params, double lr, double beta1 = 0.9,
           double beta2 = 0.999, double eps = 1e-8);

  void ZeroGrad() { flat_grad_.zero_(); }
  // Scales the gradients so their global L2 norm is at most `max_norm`;
  // returns the norm before clipping (torch::nn::utils::clip_grad_norm_).
  double ClipGradNorm(double max_norm);
  void Step();
  void set_lr(double lr) { lr_ = lr; }
  double lr() const { return lr_; }
  // Re-points the parameters at the flat buffer after they were replaced.
  void Rebind();

  void Save(torch::serialize::OutputArchive& ar) const;
  void Load(torch::serialize::InputArchive& ar);

 private:
  std::vector<torch::Tensor> params_;
  torch::Tensor flat_param_, flat_grad_, m_, v_;
  int64_t step_ = 0;
  double lr_, beta1_, beta2_, eps_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_NETS_FLAT_ADAM_H_
