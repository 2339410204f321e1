#include "services/learner/mappo/mappo.h"

#include "services/learner/nets/checkpoint_archive.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <sstream>

#include "services/learner/mappo/gae.h"

namespace tag::learn {

namespace {
torch::Tensor FromVector(const float* data, int64_t rows, int64_t cols) {
  return torch::from_blob(const_cast<float*>(data), {rows, cols}, torch::kFloat32);
}
}  // namespace

torch::Tensor PpoClipLoss(const torch::Tensor& new_lp, const torch::Tensor& old_lp,
                          const torch::Tensor& adv, double clip) {
  const torch::Tensor ratio = torch::exp(new_lp - old_lp);
  return -torch::min(ratio * adv, torch::clamp(ratio, 1.0 - clip, 1.0 + clip) * adv).mean();
}

torch::Tensor ValueLoss(const torch::Tensor& value, const torch::Tensor& target, double delta) {
  return torch::nn::functional::huber_loss(
      value, target, torch::nn::functional::HuberLossFuncOptions().delta(delta));
}

void RunningMeanStd::Update(const std::vector<float>& x) {
  if (x.empty()) return;
  double m = 0;
  for (float v : x) m += v;
  m /= x.size();
  double v2 = 0;
  for (float v : x) v2 += (v - m) * (v - m);
  v2 /= x.size();
  const double n = static_cast<double>(x.size());
  const double delta = m - mean;
  const double total = count + n;
  mean += delta * n / total;
  var = (var * count + v2 * n + delta * delta * count * n / total) / total;
  count = total;
}

double RunningMeanStd::std() const { return std::sqrt(std::max(var, 1e-8)); }

void FeatureNorm::Update(const float* x, int n, const uint8_t* use) {
  const int d = dim();
  std::vector<double> m(d, 0.0), v2(d, 0.0);
  int used = 0;
  for (int i = 0; i < n; ++i) {
    if (use && !use[i]) continue;
    ++used;
    const float* row = x + static_cast<size_t>(i) * d;
    for (int j = 0; j < d; ++j) m[j] += row[j];
  }
  if (used == 0) return;
  for (double& v : m) v /= used;
  for (int i = 0; i < n; ++i) {
    if (use && !use[i]) continue;
    const float* row = x + static_cast<size_t>(i) * d;
    for (int j = 0; j < d; ++j) v2[j] += (row[j] - m[j]) * (row[j] - m[j]);
  }
  const double nb = used, total = count + nb;
  for (int j = 0; j < d; ++j) {
    const double delta = m[j] - mean[j];
    mean[j] += delta * nb / total;
    var[j] = (var[j] * count + v2[j] + delta * delta * count * nb / total) / total;
  }
  count = total;
}

void FeatureNorm::Apply(const float* x, int n, float* out) const {
  const int d = dim();
  std::vector<float> shift(d), inv(d);
  for (int j = 0; j < d; ++j) {
    shift[j] = static_cast<float>(mean[j]);
    inv[j] = static_cast<float>(1.0 / std::sqrt(var[j] + 1e-8));
  }
  for (int i = 0; i < n; ++i) {
    const float* row = x + static_cast<size_t>(i) * d;
    float* o = out + static_cast<size_t>(i) * d;
    for (int j = 0; j < d; ++j) o[j] = std::clamp((row[j] - shift[j]) * inv[j], -10.0f, 10.0f);
  }
}

double ExplainedVariance(const std::vector<float>& x, const std::vector<float>& y,
                         const std::vector<int64_t>& idx) {
  if (idx.size() < 2) return NAN;
  double my = 0, md = 0;
  for (int64_t i : idx) {
    my += y[i];
    md += y[i] - x[i];
  }
  my /= idx.size();
  md /= idx.size();
  double vy = 0, vd = 0;
  for (int64_t i : idx) {
    vy += (y[i] - my) * (y[i] - my);
    vd += (y[i] - x[i] - md) * (y[i] - x[i] - md);
  }
  return vy > 0 ? 1.0 - vd / vy : NAN;
}

std::vector<uint8_t> AfterFailureSlots(int T, int E, int K, const std::vector<uint8_t>& alive,
                                       int window) {
  std::vector<uint8_t> out(static_cast<size_t>(T) * E, 0);
  for (int e = 0; e < E; ++e)
    for (int t = 1; t < T; ++t) {
      bool failed = false;
      for (int k = 0; k < K; ++k)
        failed |= alive[(static_cast<size_t>(t - 1) * E + e) * K + k] &&
                  !alive[(static_cast<size_t>(t) * E + e) * K + k];
      if (!failed) continue;
      for (int s = t; s < std::min(T, t + window); ++s) out[static_cast<size_t>(s) * E + e] = 1;
    }
  return out;
}

std::vector<float> MonteCarloReturns(int T, int E, int K, const std::vector<float>& rewards,
                                     double gamma) {
  std::vector<float> out(static_cast<size_t>(T) * E * K);
  for (int e = 0; e < E; ++e) {
    double g = 0;
    for (int t = T - 1; t >= 0; --t) {
      g = rewards[static_cast<size_t>(t) * E + e] + gamma * g;
      for (int k = 0; k < K; ++k) out[(static_cast<size_t>(t) * E + e) * K + k] = static_cast<float>(g);
    }
  }
  return out;
}

namespace {
// The neighbour slots present in an observation: they come first.
int PresentNeighbourSlots(const float* obs, int obs_dim) {
  using A = PolicyArch;
  const int slots = (obs_dim - A::kNonNeighbourSize) / A::kNeighbourSize;
  const float* first = obs + A::kNeighbourOffset;
  int present = 0;
  while (present < slots && first[present * A::kNeighbourSize + A::kNeighbourFeatures] > 0.5f)
    ++present;
  return present;
}
}  // namespace

void DrawNeighbourSwaps(const float* obs, int obs_dim, std::mt19937_64& rng,
                        std::vector<int>* picks) {
  for (int s = PresentNeighbourSlots(obs, obs_dim) - 1; s > 0; --s)
    picks->push_back(std::uniform_int_distribution<int>(0, s)(rng));
}

void ApplyNeighbourSwaps(float* obs, int n, int obs_dim, const int** next) {
  using A = PolicyArch;
  float tmp[A::kNeighbourSize];
  for (int j = 0; j < n; ++j) {
    float* row = obs + static_cast<size_t>(j) * obs_dim;
    float* first = row + A::kNeighbourOffset;
    // Fisher-Yates over the present slots, 7 floats at a time.
    for (int s = PresentNeighbourSlots(row, obs_dim) - 1; s > 0; --s) {
      const int r = *(*next)++;
      if (r == s) continue;
      float* a = first + s * A::kNeighbourSize;
      float* b = first + r * A::kNeighbourSize;
      std::copy_n(a, A::kNeighbourSize, tmp);
      std::copy_n(b, A::kNeighbourSize, a);
      std::copy_n(tmp, A::kNeighbourSize, b);
    }
  }
}

void ShuffleNeighbourSlots(float* obs, int n, int obs_dim, std::mt19937_64& rng) {
  std::vector<int> picks;  // a row's shuffle keeps its present count: draw all, then apply
  for (int j = 0; j < n; ++j)
    DrawNeighbourSwaps(obs + static_cast<size_t>(j) * obs_dim, obs_dim, rng, &picks);
  const int* next = picks.data();
  ApplyNeighbourSwaps(obs, n, obs_dim, &next);
}

MappoLearner::MappoLearner(const PpoConfig& cfg, int obs_dim, int num_actions, int ego_dim,
                           int slots, int neighbour_dim, int flat_dim, uint64_t seed)
    : cfg_(cfg), slots_(slots), rng_(seed) {
  torch::manual_seed(static_cast<int64_t>(seed));
  StatusOr<PolicyArch> arch =
      PolicyArch::OfKind(Name(cfg.actor), obs_dim, num_actions, cfg.actor_hidden);
  TORCH_CHECK(arch.ok(), arch.status().message());
  actor_ = ActorNet(*arch);
  if (cfg.critic == CriticArch::kTag) {
    TagCriticOptions o;
    o.ego_dim = ego_dim;
    o.neighbour_dim = neighbour_dim;
    o.hidden = cfg.critic_hidden;
    o.attn_dim = std::max(8, cfg.critic_hidden / 2);
    o.ego_skip = cfg.ego_skip;
    o.mean_pool = cfg.critic_pool == CriticPool::kMean;
    critic_ = std::make_shared<TagCriticImpl>(o);
  } else {
    critic_ = std::make_shared<MlpCriticImpl>(flat_dim, cfg.critic_hidden);
    if (cfg.critic_input_norm) input_norm_ = FeatureNorm(flat_dim);
  }
  actor_opt_ = std::make_unique<FlatAdam>(actor_->parameters(), cfg.actor_lr);
  critic_opt_ = std::make_unique<FlatAdam>(critic_->parameters(), cfg.critic_lr);
}

CriticInput MappoLearner::Inputs(const Rollout& r, int begin, int rows) const {
  CriticInput in;
  if (cfg_.critic == CriticArch::kTag) {
    in.ego = FromVector(r.ego.data() + static_cast<size_t>(begin) * r.ego_dim, rows, r.ego_dim);
    in.neighbours = torch::from_blob(
        const_cast<float*>(r.neighbours.data() +
                           static_cast<size_t>(begin) * r.slots * r.neighbour_dim),
        {rows, r.slots, r.neighbour_dim}, torch::kFloat32);
    in.mask = FromVector(r.mask.data() + static_cast<size_t>(begin) * r.slots, rows, r.slots);
  } else {
    in.flat =
        FromVector(FlatRows(r) + static_cast<size_t>(begin) * r.flat_dim, rows, r.flat_dim);
  }
  return in;
}

const float* MappoLearner::FlatRows(const Rollout& r) const {
  return cfg_.critic_input_norm ? norm_flat_.data() : r.flat.data();
}

std::vector<float> MappoLearner::Values(const Rollout& r) {
  AwaitCritic();
  torch::NoGradGuard no_grad;
  const int rows = (r.T + 1) * r.E * r.K;
  if (cfg_.critic_input_norm) {
    norm_flat_.resize(r.flat.size());
    input_norm_.Apply(r.flat.data(), rows, norm_flat_.data());
  }
  torch::Tensor v = critic_->Forward(Inputs(r, 0, rows), torch::Tensor());
  if (cfg_.value_norm) v = v * value_norm_.std() + value_norm_.mean;
  v = v.contiguous();
  return std::vector<float>(v.data_ptr<float>(), v.data_ptr<float>() + rows);
}

double MappoLearner::FitCriticStep(const Rollout& r, const std::vector<float>& returns,
                                   const int64_t* rows, int len) {
  AwaitCritic();
  TORCH_CHECK(!cfg_.critic_input_norm, "the critic test does not normalise the critic's inputs");
  const int n = (r.T + 1) * r.E * r.K;
  std::vector<float> target(len);
  for (int i = 0; i < len; ++i)
    target[i] = cfg_.value_norm
                    ? static_cast<float>((returns[rows[i]] - value_norm_.mean) / value_norm_.std())
                    : returns[rows[i]];
  const torch::Tensor idx =
      torch::from_blob(const_cast<int64_t*>(rows), {len}, torch::kInt64).clone();
  const torch::Tensor v = critic_->Forward(Inputs(r, 0, n).Index(idx), torch::Tensor());
  const torch::Tensor loss =
      ValueLoss(v, FromVector(target.data(), len, 1).squeeze(1), cfg_.huber_delta);
  critic_opt_->ZeroGrad();
  loss.backward();
  critic_opt_->ClipGradNorm(cfg_.max_grad_norm);
  critic_opt_->Step();
  return loss.item<double>();
}

void MappoLearner::DrawUpdate(const Rollout& r, std::vector<int64_t> live, Draws* d) {
  const int od = r.obs_dim;
  const bool critic_ros = cfg_.ros && cfg_.critic == CriticArch::kTag;
  const int S = slots_;
  TORCH_CHECK(!critic_ros || S <= 256, "ROS keeps a neighbour slot's index in a byte: ", S,
              " slots are more than 256");
  d->order.assign(cfg_.epochs, {});
  d->actor_swaps.clear();
  d->critic_perms.clear();
  if (critic_ros) d->critic_perms.reserve(static_cast<size_t>(cfg_.epochs) * live.size() * S);
  std::vector<int> perm(S);
  for (int epoch = 0; epoch < cfg_.epochs; ++epoch) {
    std::shuffle(live.begin(), live.end(), rng_);
    d->order[epoch] = live;
    for (size_t b = 0; b < live.size(); b += cfg_.minibatch) {
      const size_t end = std::min<size_t>(b + cfg_.minibatch, live.size());
      if (cfg_.ros_actor)  // ShuffleNeighbourSlots's picks, sample by sample
        for (size_t i = b; i < end; ++i)
          DrawNeighbourSwaps(r.obs.data() + live[i] * od, od, rng_, &d->actor_swaps);
      if (critic_ros)  // one permutation per sample of its neighbour slots and mask
        for (size_t i = b; i < end; ++i) {
          std::iota(perm.begin(), perm.end(), 0);
          std::shuffle(perm.begin(), perm.end(), rng_);
          for (int j = 0; j < S; ++j) d->critic_perms.push_back(static_cast<uint8_t>(perm[j]));
        }
    }
  }
}

MinibatchStats MappoLearner::ActorStep(const Rollout& r, const int64_t* rows, int len,
                                       const std::vector<float>& adv, double entropy_coef,
                                       const int** swap) {
  const int od = r.obs_dim;
  mb_obs_.resize(static_cast<size_t>(len) * od);
  mb_actions_.resize(len);
  mb_old_lp_.resize(len);
  mb_adv_.resize(len);
  for (int i = 0; i < len; ++i) {
    const int64_t s = rows[i];
    std::copy_n(r.obs.data() + s * od, od, mb_obs_.data() + static_cast<size_t>(i) * od);
    mb_actions_[i] = r.actions[s];
    mb_old_lp_[i] = r.log_probs[s];
    mb_adv_[i] = adv[s];
  }
  if (cfg_.ros_actor)  // ShuffleNeighbourSlots with the picks DrawUpdate made
    ApplyNeighbourSwaps(mb_obs_.data(), len, od, swap);
  actor_opt_->ZeroGrad();
  const PolicyArch& arch = actor_->arch();
  const ActorLossStats a =
      arch.kind == PolicyArch::Kind::kAttention
          ? AttentionActorPpoBackward(actor_->DenseLayers(), arch.neighbour_slots(), mb_obs_.data(),
                                      len, mb_actions_.data(), mb_old_lp_.data(), mb_adv_.data(),
                                      cfg_.clip, entropy_coef, &actor_ws_)
          : MlpActorPpoBackward(actor_->DenseLayers(), mb_obs_.data(), len, mb_actions_.data(),
                                mb_old_lp_.data(), mb_adv_.data(), cfg_.clip, entropy_coef,
                                &actor_ws_);
  actor_opt_->ClipGradNorm(cfg_.max_grad_norm);
  actor_opt_->Step();
  return {.policy_loss = a.policy_loss, .entropy = a.entropy, .approx_kl = a.approx_kl,
          .clip_fraction = a.clip_fraction};
}

MinibatchStats MappoLearner::CriticStep(const Rollout& r, const int64_t* rows, int len,
                                        const uint8_t* perm) {
  const std::vector<float>& target = critic_job_.target;
  mb_target_.resize(len);
  for (int i = 0; i < len; ++i) mb_target_[i] = target[rows[i]];
  const bool tag = cfg_.critic == CriticArch::kTag;
  if (tag) {
    const int ed = r.ego_dim, nd = r.neighbour_dim, S = slots_;
    mb_ego_.resize(static_cast<size_t>(len) * ed);
    mb_nb_.resize(static_cast<size_t>(len) * S * nd);
    mb_mask_.resize(static_cast<size_t>(len) * S);
    for (int i = 0; i < len; ++i) {
      const int64_t s = rows[i];
      std::copy_n(r.ego.data() + s * ed, ed, mb_ego_.data() + static_cast<size_t>(i) * ed);
      for (int j = 0; j < S; ++j) {
        const int from = perm ? perm[static_cast<size_t>(i) * S + j] : j;
        std::copy_n(r.neighbours.data() + (s * S + from) * nd, nd,
                    mb_nb_.data() + (static_cast<size_t>(i) * S + j) * nd);
        mb_mask_[static_cast<size_t>(i) * S + j] = r.mask[s * S + from];
      }
    }
  } else {
    const int fd = r.flat_dim;
    mb_flat_.resize(static_cast<size_t>(len) * fd);
    for (int i = 0; i < len; ++i)
      std::copy_n(FlatRows(r) + rows[i] * fd, fd, mb_flat_.data() + static_cast<size_t>(i) * fd);
  }
  critic_opt_->ZeroGrad();
  const CriticLossStats c =
      tag ? TagCriticHuberBackward(static_cast<const TagCriticImpl&>(*critic_).Params(),
                                   mb_ego_.data(), mb_nb_.data(), mb_mask_.data(), len, slots_,
                                   mb_target_.data(), cfg_.huber_delta, &critic_ws_)
          : MlpCriticHuberBackward(static_cast<const MlpCriticImpl&>(*critic_).DenseLayers(),
                                   mb_flat_.data(), len, mb_target_.data(), cfg_.huber_delta,
                                   &critic_ws_);
  critic_opt_->ClipGradNorm(cfg_.max_grad_norm);
  critic_opt_->Step();
  return {.value_loss = c.value_loss, .attention_entropy = c.attention_entropy,
          .present_neighbours = c.present_neighbours};
}

namespace {
// Every epoch's minibatches of the drawn sample orders, in order: `step` on
// each, what the last epoch's give summed into `sum`.
void RunEpochs(
    const std::vector<std::vector<int64_t>>& orders, int minibatch,
    const std::function<MinibatchStats(const int64_t* rows, int len, bool last_epoch)>& step,
    MinibatchStats* sum, int* minibatches) {
  for (size_t epoch = 0; epoch < orders.size(); ++epoch) {
    const std::vector<int64_t>& order = orders[epoch];
    const bool last_epoch = epoch + 1 == orders.size();
    for (size_t b = 0; b < order.size(); b += minibatch) {
      const int len = static_cast<int>(std::min<int64_t>(minibatch, order.size() - b));
      const MinibatchStats m = step(order.data() + b, len, last_epoch);
      if (!last_epoch) continue;
      sum->Add(m);
      ++*minibatches;
    }
  }
}
}  // namespace

void MappoLearner::RunCriticEpochs() {
  CriticJob& c = critic_job_;
  const Rollout& r = *c.rollout;
  const bool with_perms = !draws_.critic_perms.empty();
  const uint8_t* perm = draws_.critic_perms.data();
  RunEpochs(
      draws_.order, cfg_.minibatch,
      [&](const int64_t* rows, int len, bool /*last_epoch*/) {
        const MinibatchStats m = CriticStep(r, rows, len, with_perms ? perm : nullptr);
        if (with_perms) perm += static_cast<size_t>(len) * slots_;
        return m;
      },
      &c.sum, &c.minibatches);
}

void MappoLearner::AwaitCritic() {
  CriticJob& c = critic_job_;
  if (!c.pending) return;
  c.pending = false;
  if (c.on_lane)
    lane_->Wait();
  else
    RunCriticEpochs();
}

// The samples that learn: the agent acted with the policy (a late actor's
// hover, or a dead UAV, gives no loss).
std::vector<int64_t> MappoLearner::LearningSamples(const Rollout& r, UpdateStats* st) const {
  std::vector<int64_t> live;
  const int n = r.T * r.E * r.K;
  for (int i = 0; i < n; ++i) {
    if (r.alive[i] && !r.acted[i]) ++st->late_samples;
    if (r.acted[i]) live.push_back(i);
  }
  st->samples = static_cast<int>(live.size());
  return live;
}

void MappoLearner::RecordDiagnostics(const Rollout& r, const std::vector<float>& values,
                                     const std::vector<float>& ret,
                                     const std::vector<int64_t>& live, UpdateStats* st) const {
  st->explained_variance = ExplainedVariance(values, ret, live);
  const std::vector<uint8_t> after = AfterFailureSlots(r.T, r.E, r.K, r.alive, 30);
  std::vector<int64_t> after_live;
  int hovers = 0;
  for (int64_t i : live) {
    if (after[i / r.K]) after_live.push_back(i);
    hovers += r.actions[i] == kHoverAction;
  }
  st->explained_variance_after_failure = ExplainedVariance(values, ret, after_live);
  const std::vector<float> mc = MonteCarloReturns(r.T, r.E, r.K, r.rewards, cfg_.gamma);
  st->explained_variance_mc = ExplainedVariance(values, mc, live);
  st->explained_variance_mc_after_failure = ExplainedVariance(values, mc, after_live);
  st->hover_share = static_cast<double>(hovers) / live.size();
}

void MappoLearner::NormaliseAdvantagesAndTargets(const std::vector<int64_t>& live,
                                                 const std::vector<float>& ret,
                                                 std::vector<float>* adv,
                                                 std::vector<float>* target) {
  std::vector<float> live_ret;
  live_ret.reserve(live.size());
  for (int64_t i : live) live_ret.push_back(ret[i]);
  if (cfg_.value_norm) value_norm_.Update(live_ret);
  double mean = 0, spread = 0;
  for (int64_t i : live) mean += (*adv)[i];
  mean /= live.size();
  for (int64_t i : live) spread += ((*adv)[i] - mean) * ((*adv)[i] - mean);
  spread = std::sqrt(spread / live.size()) + 1e-8;
  target->assign(adv->size(), 0.0f);
  for (int64_t i : live) {
    (*adv)[i] = static_cast<float>(((*adv)[i] - mean) / spread);
    (*target)[i] = cfg_.value_norm
                       ? static_cast<float>((ret[i] - value_norm_.mean) / value_norm_.std())
                       : ret[i];
  }
}

void MappoLearner::ApplySchedules(double progress, UpdateStats* st) {
  const double frac = std::clamp(progress, 0.0, 1.0);
  st->entropy_coef = cfg_.entropy_start + (cfg_.entropy_end - cfg_.entropy_start) * frac;
  const double lr_scale = cfg_.anneal_lr ? std::max(1.0 - frac, 0.0) : 1.0;
  st->actor_lr = cfg_.actor_lr * lr_scale;
  actor_opt_->set_lr(cfg_.actor_lr * lr_scale);
  critic_opt_->set_lr(cfg_.critic_lr * lr_scale);
}

void MinibatchStats::Add(const MinibatchStats& o) {
  policy_loss += o.policy_loss;
  value_loss += o.value_loss;
  entropy += o.entropy;
  approx_kl += o.approx_kl;
  clip_fraction += o.clip_fraction;
  attention_entropy += o.attention_entropy;
  present_neighbours += o.present_neighbours;
}

MinibatchStats MappoLearner::TorchStep(const UpdateBatch& batch, const int64_t* rows, int len,
                                       bool last_epoch, const int** swap, const uint8_t** perm) {
  const bool tag = cfg_.critic == CriticArch::kTag;
  const TorchBatch& t = *batch.torch;
  const torch::Tensor idx =
      torch::from_blob(const_cast<int64_t*>(rows), {len}, torch::kInt64).clone();
  // Actor: PPO-clip with an entropy bonus.
  torch::Tensor obs = t.obs.index_select(0, idx);
  if (cfg_.ros_actor)  // index_select copied: the minibatch's own rows, DrawUpdate's picks
    ApplyNeighbourSwaps(obs.data_ptr<float>(), len, batch.rollout.obs_dim, swap);
  const torch::Tensor lp_all = actor_->LogProbs(obs);
  const torch::Tensor new_lp =
      lp_all.gather(1, t.actions.index_select(0, idx).unsqueeze(1)).squeeze(1);
  const torch::Tensor old_lp = t.old_log_probs.index_select(0, idx);
  const torch::Tensor a = t.advantages.index_select(0, idx);
  const torch::Tensor policy_loss = PpoClipLoss(new_lp, old_lp, a, cfg_.clip);
  const torch::Tensor entropy = -(torch::exp(lp_all) * lp_all).sum(-1).mean();
  const torch::Tensor actor_loss = policy_loss - batch.entropy_coef * entropy;

  // Critic: Huber loss on the normalised return, ROS on the neighbours.
  torch::Tensor slot_order;
  if (cfg_.ros && tag) {  // DrawUpdate's permutations, as the indices Forward takes
    const size_t n = static_cast<size_t>(len) * slots_;
    perm_buf_.assign(*perm, *perm + n);
    *perm += n;
    slot_order = torch::from_blob(perm_buf_.data(), {len, slots_}, torch::kInt64);
  }
  const torch::Tensor v = critic_->Forward(t.critic.Index(idx), slot_order);
  const torch::Tensor value_loss = ValueLoss(v, t.targets.index_select(0, idx), cfg_.huber_delta);
  // One backward pass for both losses: their graphs share nothing, so
  // each network gets exactly its own gradient.
  actor_opt_->ZeroGrad();
  critic_opt_->ZeroGrad();
  (actor_loss + value_loss).backward();
  actor_opt_->ClipGradNorm(cfg_.max_grad_norm);
  critic_opt_->ClipGradNorm(cfg_.max_grad_norm);
  actor_opt_->Step();
  critic_opt_->Step();

  MinibatchStats m;
  if (!last_epoch) return m;  // statistics of the last epoch only
  torch::NoGradGuard no_grad;
  m.policy_loss = policy_loss.item<double>();
  m.value_loss = value_loss.item<double>();
  m.entropy = entropy.item<double>();
  m.approx_kl = (old_lp - new_lp).mean().item<double>();
  const torch::Tensor ratio = torch::exp(new_lp - old_lp);
  m.clip_fraction = ((ratio - 1.0).abs() > cfg_.clip).to(torch::kFloat32).mean().item<double>();
  if (tag) {
    const auto& critic = static_cast<const TagCriticImpl&>(*critic_);
    const torch::Tensor& alpha = critic.last_attention();
    m.attention_entropy =
        -(alpha * torch::log(alpha.clamp_min(1e-12))).sum(-1).mean().item<double>();
    m.present_neighbours =
        (critic.last_mask() > 0.5).sum(-1).to(torch::kFloat64).mean().item<double>();
  }
  return m;
}

MappoLearner::~MappoLearner() {
  // The lane's job uses the members declared after it, destroyed first.
  if (!critic_job_.pending || !critic_job_.on_lane) return;
  try {
    lane_->Wait();
  } catch (...) {  // a destructor does not throw; that update is lost with the learner
  }
}

UpdateStats MappoLearner::Update(const Rollout& r, double progress) {
  UpdateStats st = BeginUpdate(r, progress);
  FinishUpdate(&st);
  return st;
}

UpdateStats MappoLearner::BeginUpdate(const Rollout& r, double progress) {
  AwaitCritic();  // the last update's, if its caller did not finish it
  UpdateStats st;
  const int n = r.T * r.E * r.K;
  // The input statistics take this rollout in first (its alive rows, the
  // bootstrap row included), so its values and its update see the same scale.
  if (cfg_.critic_input_norm)
    input_norm_.Update(r.flat.data(), (r.T + 1) * r.E * r.K, r.alive.data());
  const std::vector<float> values = Values(r);
  std::vector<float> adv(n), ret(n), target;
  ComputeGae(r.T, r.E, r.K, r.rewards.data(), values.data(), r.alive.data(),
             static_cast<float>(cfg_.gamma), static_cast<float>(cfg_.gae_lambda), adv.data(),
             ret.data());
  std::vector<int64_t> live = LearningSamples(r, &st);
  if (live.empty()) return st;
  RecordDiagnostics(r, values, ret, live, &st);
  NormaliseAdvantagesAndTargets(live, ret, &adv, &target);
  ApplySchedules(progress, &st);

  // The engine: the hand-written passes (eigen) or LibTorch autograd
  // (nets/eigen_backprop.h; both give the same gradients).
  MinibatchStats sum;
  DrawUpdate(r, std::move(live), &draws_);
  if (cfg_.engine == UpdateEngine::kEigen) {
    CriticJob& c = critic_job_;
    c.rollout = &r;
    c.target = std::move(target);
    c.sum = MinibatchStats();
    c.minibatches = 0;
    c.pending = true;
    c.on_lane = cfg_.update_threads > 1;
    if (c.on_lane) {
      if (!lane_) lane_ = std::make_unique<WorkerLane>();
      if (!c.run) c.run = [this] { RunCriticEpochs(); };
      lane_->Start(&c.run);
    }
    const int* swap = draws_.actor_swaps.data();
    RunEpochs(
        draws_.order, cfg_.minibatch,
        [&](const int64_t* rows, int len, bool /*last_epoch*/) {
          return ActorStep(r, rows, len, adv, st.entropy_coef, &swap);
        },
        &sum, &st.minibatches);
  } else {
    TorchBatch t;
    t.obs = FromVector(r.obs.data(), n, r.obs_dim);
    t.actions = torch::from_blob(const_cast<int64_t*>(r.actions.data()), {n}, torch::kInt64);
    t.old_log_probs = FromVector(r.log_probs.data(), n, 1).squeeze(1);
    t.advantages = FromVector(adv.data(), n, 1).squeeze(1);
    t.targets = FromVector(target.data(), n, 1).squeeze(1);
    t.critic = Inputs(r, 0, n);
    const UpdateBatch batch{r, adv, target, st.entropy_coef, &t};
    const int* swap = draws_.actor_swaps.data();
    const uint8_t* perm = draws_.critic_perms.data();
    RunEpochs(
        draws_.order, cfg_.minibatch,
        [&](const int64_t* rows, int len, bool last_epoch) {
          return TorchStep(batch, rows, len, last_epoch, &swap, &perm);
        },
        &sum, &st.minibatches);
    if (st.minibatches) {
      st.value_loss = sum.value_loss / st.minibatches;
      if (cfg_.critic == CriticArch::kTag) {
        st.attention_entropy = sum.attention_entropy / st.minibatches;
        st.present_neighbours = sum.present_neighbours / st.minibatches;
      }
    }
  }
  if (st.minibatches) {
    st.policy_loss = sum.policy_loss / st.minibatches;
    st.entropy = sum.entropy / st.minibatches;
    st.approx_kl = sum.approx_kl / st.minibatches;
    st.clip_fraction = sum.clip_fraction / st.minibatches;
  }
  ++policy_version_;
  return st;
}

void MappoLearner::FinishUpdate(UpdateStats* st) {
  CriticJob& c = critic_job_;
  if (!c.pending) return;  // nothing left: the libtorch engine, or no sample learnt
  AwaitCritic();
  if (c.minibatches) {
    st->value_loss = c.sum.value_loss / c.minibatches;
    if (cfg_.critic == CriticArch::kTag) {
      st->attention_entropy = c.sum.attention_entropy / c.minibatches;
      st->present_neighbours = c.sum.present_neighbours / c.minibatches;
    }
  }
}

void MappoLearner::Save(const std::string& path, const std::string& extra_key,
                        const std::string& extra_value) const {
  TORCH_CHECK(!critic_job_.pending, "MappoLearner::Save between BeginUpdate and FinishUpdate");
  torch::serialize::OutputArchive ar;
  WritePart(ar, "actor", *actor_);
  WritePart(ar, "critic", *critic_);
  WritePart(ar, "actor_opt", *actor_opt_);
  WritePart(ar, "critic_opt", *critic_opt_);
  ar.write("value_norm", torch::tensor({value_norm_.mean, value_norm_.var, value_norm_.count},
                                       torch::kFloat64));
  ar.write("critic_kind", c10::IValue(Name(cfg_.critic)));
  ar.write("critic_variant", c10::IValue(CriticVariant(cfg_)));
  if (cfg_.critic_input_norm) {
    std::vector<double> norm = input_norm_.mean;
    norm.insert(norm.end(), input_norm_.var.begin(), input_norm_.var.end());
    norm.push_back(input_norm_.count);
    ar.write("critic_input_norm", torch::tensor(norm, torch::kFloat64));
  }
  ar.write("actor_arch", c10::IValue(actor_->arch().Name()));
  WriteVersionAndRng(ar, policy_version_, rng_, extra_key, extra_value);
  SaveArchiveAtomically(ar, path);
}

std::string MappoLearner::Load(const std::string& path, const std::string& extra_key) {
  AwaitCritic();
  torch::serialize::InputArchive ar;
  ar.load_from(path);
  c10::IValue kind;
  ar.read("critic_kind", kind);
  TORCH_CHECK(kind.toStringRef() == Name(cfg_.critic), "checkpoint ", path, " holds a '",
              kind.toStringRef(), "' critic, not '", Name(cfg_.critic), "'");
  c10::IValue variant;
  // Absent before the critic variants: the default one.
  const std::string held = ar.try_read("critic_variant", variant)
                               ? variant.toStringRef()
                               : CriticVariant(PpoConfig{.critic = cfg_.critic});
  TORCH_CHECK(held == CriticVariant(cfg_), "checkpoint ", path, " holds a critic '", held,
              "', not '", CriticVariant(cfg_), "'");
  c10::IValue actor_arch;
  if (ar.try_read("actor_arch", actor_arch))  // absent before the attention actor: an MLP
    TORCH_CHECK(actor_arch.toStringRef() == actor_->arch().Name(), "checkpoint ", path,
                " holds an actor ", actor_arch.toStringRef(), ", not ", actor_->arch().Name());
  ReadPart(ar, "actor", *actor_);
  ReadPart(ar, "critic", *critic_);
  actor_opt_->Rebind();  // load replaced the parameters' storage
  critic_opt_->Rebind();
  ReadPart(ar, "actor_opt", *actor_opt_);
  ReadPart(ar, "critic_opt", *critic_opt_);
  torch::Tensor vn;
  ar.read("value_norm", vn);
  value_norm_.mean = vn[0].item<double>();
  value_norm_.var = vn[1].item<double>();
  value_norm_.count = vn[2].item<double>();
  if (cfg_.critic_input_norm) {
    torch::Tensor norm;
    ar.read("critic_input_norm", norm);
    const int d = input_norm_.dim();
    TORCH_CHECK(norm.numel() == 2 * d + 1, "checkpoint ", path, ": critic_input_norm holds ",
                norm.numel(), " numbers, not ", 2 * d + 1);
    const double* p = norm.data_ptr<double>();
    input_norm_.mean.assign(p, p + d);
    input_norm_.var.assign(p + d, p + 2 * d);
    input_norm_.count = p[2 * d];
  }
  return ReadVersionAndRng(ar, &policy_version_, &rng_, extra_key);
}

}  // namespace tag::learn
