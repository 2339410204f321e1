#include "services/learner/qmix/qmix.h"

#include "services/learner/nets/checkpoint_archive.h"

#include <cstring>

namespace tag::learn {

QmixMixerImpl::QmixMixerImpl(int num_agents, int state_dim, int embed, int hypernet_hidden)
    : num_agents_(num_agents), embed_(embed) {
  hyper_w1_ = register_module("hyper_w1", torch::nn::Linear(state_dim, num_agents * embed));
  hyper_b1_ = register_module("hyper_b1", torch::nn::Linear(state_dim, embed));
  hyper_w2_ = register_module("hyper_w2", torch::nn::Linear(state_dim, embed));
  hyper_b2_hidden_ = register_module("hyper_b2_hidden", torch::nn::Linear(state_dim, hypernet_hidden));
  hyper_b2_out_ = register_module("hyper_b2_out", torch::nn::Linear(hypernet_hidden, 1));
}

torch::Tensor QmixMixerImpl::FirstLayerWeights(const torch::Tensor& state) {
  return torch::abs(hyper_w1_->forward(state)).view({-1, num_agents_, embed_});
}

torch::Tensor QmixMixerImpl::SecondLayerWeights(const torch::Tensor& state) {
  return torch::abs(hyper_w2_->forward(state));
}

torch::Tensor QmixMixerImpl::forward(const torch::Tensor& q, const torch::Tensor& alive,
                                     const torch::Tensor& state) {
  const torch::Tensor masked_q = (q * alive).unsqueeze(1);                 // [B, 1, K]
  const torch::Tensor b1 = hyper_b1_->forward(state).unsqueeze(1);         // [B, 1, E]
  const torch::Tensor hidden = torch::elu(torch::bmm(masked_q, FirstLayerWeights(state)) + b1);
  const torch::Tensor w2 = SecondLayerWeights(state).unsqueeze(-1);        // [B, E, 1]
  const torch::Tensor b2 = hyper_b2_out_->forward(torch::relu(hyper_b2_hidden_->forward(state)));
  return (torch::bmm(hidden, w2).squeeze(-1) + b2).squeeze(-1);            // [B]
}

EpisodeReplay::EpisodeReplay(int capacity_episodes, int slots, int num_agents, int obs_dim,
                             int state_dim)
    : capacity_(capacity_episodes), T_(slots), K_(num_agents), obs_dim_(obs_dim),
      state_dim_(state_dim) {
  const int64_t rows = static_cast<int64_t>(capacity_) * (T_ + 1);
  obs_ = torch::zeros({rows, K_, obs_dim_});
  state_ = torch::zeros({rows, state_dim_});
  alive_ = torch::zeros({rows, K_});
  actions_ = torch::zeros({rows, K_}, torch::kInt64);
  reward_ = torch::zeros({rows});
}

void EpisodeReplay::BeginEpisodes(int count) {
  TORCH_CHECK(count <= capacity_, "replay of ", capacity_, " episodes cannot take ", count,
              " at once");
  open_.clear();
  completed_ = 0;
  for (int i = 0; i < count; ++i) {
    open_.push_back(next_);
    next_ = (next_ + 1) % capacity_;
  }
  // The ring slots reused now no longer hold complete episodes.
  stored_ = std::max(0, std::min(stored_, capacity_ - count));
}

void EpisodeReplay::AddRow(int t, int first_env, const rollout::StepRecord& rec) {
  TORCH_CHECK(first_env >= 0 && first_env + rec.num_envs <= static_cast<int>(open_.size()) &&
                  rec.num_agents == K_ &&
                  rec.obs_dim == obs_dim_ && rec.state_dim == state_dim_ && t >= 0 && t <= T_,
              "replay row does not fit the buffer");
  float* obs = obs_.data_ptr<float>();
  float* state = state_.data_ptr<float>();
  float* alive = alive_.data_ptr<float>();
  int64_t* actions = actions_.data_ptr<int64_t>();
  float* reward = reward_.data_ptr<float>();
  for (int e = 0; e < rec.num_envs; ++e) {
    const int64_t row = static_cast<int64_t>(open_[first_env + e]) * (T_ + 1) + t;
    std::memcpy(obs + row * K_ * obs_dim_, &rec.obs[size_t(e) * K_ * obs_dim_],
                sizeof(float) * K_ * obs_dim_);
    std::memcpy(state + row * state_dim_, &rec.global_state[size_t(e) * state_dim_],
                sizeof(float) * state_dim_);
    for (int k = 0; k < K_; ++k) {
      const bool up = rec.alive[e * K_ + k] != 0;
      alive[row * K_ + k] = up ? 1.0f : 0.0f;
      // A failed agent's action is masked out; 0 keeps the gather in range.
      actions[row * K_ + k] = (t < T_ && up) ? rec.actions[e * K_ + k] : 0;
    }
    reward[row] = t < T_ ? rec.rewards[e] : 0.0f;
  }
  if (t < T_) return;
  completed_ += rec.num_envs;
  if (completed_ == static_cast<int>(open_.size())) {
    // All complete: they now end just before next_.
    stored_ = std::min(capacity_, stored_ + completed_);
    open_.clear();
    completed_ = 0;
  }
}

TransitionBatch EpisodeReplay::Sample(int batch, std::mt19937_64& rng) const {
  TORCH_CHECK(stored_ > 0, "sampling an empty replay buffer");
  // The complete episodes are the `stored_` ring slots before the open ones
  // (before next_ when none is open).
  const int first_open = open_.empty() ? next_ : open_.front();
  std::uniform_int_distribution<int> pick_episode(0, stored_ - 1), pick_slot(0, T_ - 1);
  std::vector<int64_t> rows(batch);
  for (int b = 0; b < batch; ++b) {
    const int ep = ((first_open - 1 - pick_episode(rng)) % capacity_ + capacity_) % capacity_;
    rows[b] = static_cast<int64_t>(ep) * (T_ + 1) + pick_slot(rng);
  }
  const torch::Tensor idx = torch::tensor(rows, torch::kInt64);
  const torch::Tensor next = idx + 1;
  TransitionBatch out;
  out.obs = obs_.index_select(0, idx);
  out.next_obs = obs_.index_select(0, next);
  out.state = state_.index_select(0, idx);
  out.next_state = state_.index_select(0, next);
  out.alive = alive_.index_select(0, idx);
  out.next_alive = alive_.index_select(0, next);
  out.actions = actions_.index_select(0, idx);
  out.reward = reward_.index_select(0, idx);
  return out;
}

void EpisodeReplay::Save(torch::serialize::OutputArchive& ar) const {
  ar.write("obs", obs_);
  ar.write("state", state_);
  ar.write("alive", alive_);
  ar.write("actions", actions_);
  ar.write("reward", reward_);
  ar.write("ring", torch::tensor({static_cast<int64_t>(next_), static_cast<int64_t>(stored_)}));
}

void EpisodeReplay::Load(torch::serialize::InputArchive& ar) {
  torch::Tensor obs, state, alive, actions, reward, ring;
  ar.read("obs", obs);
  ar.read("state", state);
  ar.read("alive", alive);
  ar.read("actions", actions);
  ar.read("reward", reward);
  ar.read("ring", ring);
  TORCH_CHECK(obs.sizes() == obs_.sizes() && state.sizes() == state_.sizes(),
              "the checkpoint's replay buffer has another shape");
  obs_ = obs;
  state_ = state;
  alive_ = alive;
  actions_ = actions;
  reward_ = reward;
  next_ = static_cast<int>(ring[0].item<int64_t>());
  stored_ = static_cast<int>(ring[1].item<int64_t>());
  open_.clear();
  completed_ = 0;
}

namespace {

void CopyParameters(torch::nn::Module& from, torch::nn::Module& to) {
  torch::NoGradGuard no_grad;
  auto src = from.parameters();
  auto dst = to.parameters();
  for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
}

}  // namespace

QmixLearner::QmixLearner(const QmixConfig& cfg, int num_agents, int obs_dim, int num_actions,
                         int state_dim, int slots, uint64_t seed)
    : cfg_(cfg), K_(num_agents), obs_dim_(obs_dim), num_actions_(num_actions),
      replay_(cfg.replay_episodes, slots, num_agents, obs_dim, state_dim), rng_(seed) {
  torch::manual_seed(seed);
  const PolicyArch arch = PolicyArch::Mlp(obs_dim, num_actions, cfg.agent_hidden);
  agent_ = ActorNet(arch);
  target_agent_ = ActorNet(arch);
  mixer_ = QmixMixer(num_agents, state_dim, cfg.mixer_embed, cfg.hypernet_hidden);
  target_mixer_ = QmixMixer(num_agents, state_dim, cfg.mixer_embed, cfg.hypernet_hidden);
  CopyParameters(*agent_, *target_agent_);
  CopyParameters(*mixer_, *target_mixer_);
  for (auto& p : target_agent_->parameters()) p.set_requires_grad(false);
  for (auto& p : target_mixer_->parameters()) p.set_requires_grad(false);
  std::vector<torch::Tensor> params = agent_->parameters();
  for (auto& p : mixer_->parameters()) params.push_back(p);
  opt_ = std::make_unique<FlatAdam>(params, cfg.lr);
}

double QmixLearner::Epsilon(double progress) const {
  if (cfg_.epsilon_anneal_share <= 0) return cfg_.epsilon_end;
  const double f = std::clamp(progress / cfg_.epsilon_anneal_share, 0.0, 1.0);
  return cfg_.epsilon_start + f * (cfg_.epsilon_end - cfg_.epsilon_start);
}

torch::Tensor QmixLearner::Loss(const TransitionBatch& b, double* q_tot_mean) {
  const int64_t B = b.obs.size(0);
  const torch::Tensor q_all = agent_->Outputs(b.obs.view({B * K_, obs_dim_})).view({B, K_, -1});
  const torch::Tensor q_taken = q_all.gather(2, b.actions.unsqueeze(2)).squeeze(2);
  const torch::Tensor q_tot = mixer_->forward(q_taken, b.alive, b.state);
  torch::Tensor target;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor next_obs = b.next_obs.view({B * K_, obs_dim_});
    const torch::Tensor q_next_target = target_agent_->Outputs(next_obs).view({B, K_, -1});
    torch::Tensor q_next;
    if (cfg_.double_q) {
      const torch::Tensor best = agent_->Outputs(next_obs).view({B, K_, -1}).argmax(2, true);
      q_next = q_next_target.gather(2, best).squeeze(2);
    } else {
      q_next = std::get<0>(q_next_target.max(2));
    }
    // The episode's end is a time limit, not a terminal state: bootstrap.
    target = b.reward + cfg_.gamma * target_mixer_->forward(q_next, b.next_alive, b.next_state);
  }
  if (q_tot_mean) *q_tot_mean = q_tot.mean().item<double>();
  return torch::mse_loss(q_tot, target);
}

QmixStats QmixLearner::Train(int steps) {
  QmixStats st;
  if (replay_.episodes() < std::max(1, cfg_.warmup_episodes)) return st;
  for (int i = 0; i < steps; ++i) {
    const TransitionBatch batch = replay_.Sample(cfg_.batch_size, rng_);
    double q_tot = 0;
    torch::Tensor loss = Loss(batch, &q_tot);
    opt_->ZeroGrad();
    loss.backward();
    st.grad_norm += opt_->ClipGradNorm(cfg_.max_grad_norm);
    opt_->Step();
    UpdateTargets();
    st.loss += loss.item<double>();
    st.q_tot += q_tot;
    ++st.steps;
  }
  if (st.steps > 0) {
    st.loss /= st.steps;
    st.q_tot /= st.steps;
    st.grad_norm /= st.steps;
    ++policy_version_;
  }
  return st;
}

void QmixLearner::UpdateTargets() {
  torch::NoGradGuard no_grad;
  const double tau = cfg_.target_tau;
  auto polyak = [tau](torch::nn::Module& online, torch::nn::Module& target) {
    auto src = online.parameters();
    auto dst = target.parameters();
    for (size_t i = 0; i < src.size(); ++i) dst[i].mul_(1.0 - tau).add_(src[i], tau);
  };
  polyak(*agent_, *target_agent_);
  polyak(*mixer_, *target_mixer_);
}

void QmixLearner::Save(const std::string& path, const std::string& extra_key,
                       const std::string& extra_value, bool with_replay) const {
  torch::serialize::OutputArchive ar;
  WritePart(ar, "agent", *agent_);
  WritePart(ar, "target_agent", *target_agent_);
  WritePart(ar, "mixer", *mixer_);
  WritePart(ar, "target_mixer", *target_mixer_);
  WritePart(ar, "opt", *opt_);
  ar.write("learner_kind", c10::IValue(std::string("qmix")));
  ar.write("has_replay", torch::tensor({with_replay ? int64_t{1} : int64_t{0}}));
  if (with_replay) {
    torch::serialize::OutputArchive replay_ar;
    replay_.Save(replay_ar);
    ar.write("replay", replay_ar);
  }
  WriteVersionAndRng(ar, policy_version_, rng_, extra_key, extra_value);
  SaveArchiveAtomically(ar, path);
}

std::string QmixLearner::Load(const std::string& path, const std::string& extra_key) {
  torch::serialize::InputArchive ar;
  ar.load_from(path);
  c10::IValue kind;
  ar.read("learner_kind", kind);
  TORCH_CHECK(kind.toStringRef() == "qmix", "checkpoint ", path, " is not a QMIX checkpoint");
  ReadPart(ar, "agent", *agent_);
  ReadPart(ar, "target_agent", *target_agent_);
  ReadPart(ar, "mixer", *mixer_);
  ReadPart(ar, "target_mixer", *target_mixer_);
  opt_->Rebind();  // load replaced the parameters' storage
  ReadPart(ar, "opt", *opt_);
  torch::Tensor has_replay;
  ar.read("has_replay", has_replay);
  if (has_replay[0].item<int64_t>() != 0) {
    torch::serialize::InputArchive replay_ar;
    ar.read("replay", replay_ar);
    replay_.Load(replay_ar);
  }
  return ReadVersionAndRng(ar, &policy_version_, &rng_, extra_key);
}

}  // namespace tag::learn
