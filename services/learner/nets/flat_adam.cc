#include "services/learner/nets/flat_adam.h"

#include <cmath>

namespace tag::learn {

FlatAdam::FlatAdam(std::vector<torch::Tensor> params, double lr, double beta1, double beta2,
                   double eps)
    : params_(std::move(params)), lr_(lr), beta1_(beta1), beta2_(beta2), eps_(eps) {
  int64_t total = 0;
  for (const auto& p : params_) total += p.numel();
  flat_param_ = torch::empty({total}, torch::kFloat32);
  flat_grad_ = torch::zeros({total}, torch::kFloat32);
  m_ = torch::zeros({total}, torch::kFloat32);
  v_ = torch::zeros({total}, torch::kFloat32);
  Rebind();
}

void FlatAdam::Rebind() {
  torch::NoGradGuard no_grad;
  int64_t off = 0;
  for (auto& p : params_) {
    const int64_t n = p.numel();
    torch::Tensor slot = flat_param_.narrow(0, off, n);
    slot.copy_(p.detach().reshape({-1}));
    p.set_data(slot.view(p.sizes()));
    // Autograd accumulates into an existing gradient in place.
    p.mutable_grad() = flat_grad_.narrow(0, off, n).view(p.sizes());
    off += n;
  }
}

double FlatAdam::ClipGradNorm(double max_norm) {
  torch::NoGradGuard no_grad;
  const double norm = flat_grad_.norm().item<double>();
  const double coef = max_norm / (norm + 1e-6);
  if (coef < 1.0) flat_grad_.mul_(coef);
  return norm;
}

void FlatAdam::Step() {
  torch::NoGradGuard no_grad;
  ++step_;
  m_.mul_(beta1_).add_(flat_grad_, 1.0 - beta1_);
  v_.mul_(beta2_).addcmul_(flat_grad_, flat_grad_, 1.0 - beta2_);
  const double bias1 = 1.0 - std::pow(beta1_, static_cast<double>(step_));
  const double bias2 = 1.0 - std::pow(beta2_, static_cast<double>(step_));
  // p -= lr / bias1 * m / (sqrt(v) / sqrt(bias2) + eps), as torch's Adam.
  const torch::Tensor denom = (v_.sqrt() / std::sqrt(bias2)).add_(eps_);
  flat_param_.addcdiv_(m_, denom, -lr_ / bias1);
}

void FlatAdam::Save(torch::serialize::OutputArchive& ar) const {
  ar.write("m", m_);
  ar.write("v", v_);
  ar.write("step", torch::tensor({step_}));
}

void FlatAdam::Load(torch::serialize::InputArchive& ar) {
  torch::Tensor m, v, step;
  ar.read("m", m);
  ar.read("v", v);
  ar.read("step", step);
  TORCH_CHECK(m.numel() == m_.numel(), "optimiser state of another network size");
  m_.copy_(m);
  v_.copy_(v);
  step_ = step[0].item<int64_t>();
}

}  // namespace tag::learn
