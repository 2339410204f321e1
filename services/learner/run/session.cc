#include "services/learner/run/session.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include "services/learner/mappo/mappo.h"
#include "services/learner/run/qmix_session.h"
#include "services/learner/run/run_book.h"

namespace tag::learn {

StatusOr<std::unique_ptr<LearnerSession>> OpenSession(const SessionOptions& opt,
                                                      const rollout::EnvSpec& spec,
                                                      const PpoConfig& ppo,
                                                      const QmixConfig& qmix) {
  if (opt.method == "qmix") {
    StatusOr<std::unique_ptr<QmixSession>> s = QmixSession::Open(opt, spec, qmix);
    if (!s.ok()) return s.status();
    return std::unique_ptr<LearnerSession>(std::move(*s));
  }
  StatusOr<std::unique_ptr<TrainingSession>> s = TrainingSession::Open(opt, spec, ppo);
  if (!s.ok()) return s.status();
  return std::unique_ptr<LearnerSession>(std::move(*s));
}

StatusOr<CriticArch> CriticForMethod(const std::string& method) {
  if (method == "tag-mappo") return CriticArch::kTag;
  if (method == "mlp-mappo") return CriticArch::kMlp;
  return Status::Error("unknown method '" + method + "' (expected tag-mappo or mlp-mappo)");
}

Status CheckCriticSettings(const PpoConfig& ppo) {
  // A setting of the other critic would be silently ignored: refuse it.
  const bool tag = ppo.critic == CriticArch::kTag;
  if (!tag && ppo.critic_pool != CriticPool::kAttention)
    return Status::Error("ppo.critic_pool=" + Name(ppo.critic_pool) +
                         " is a setting of the TA-GAT critic (tag-mappo), not of mlp-mappo");
  if (!tag && ppo.critic_neighbours != CriticNeighbours::kAll)
    return Status::Error("ppo.critic_neighbours=" + Name(ppo.critic_neighbours) +
                         " is a setting of the TA-GAT critic (tag-mappo), not of mlp-mappo");
  if (tag && ppo.critic_state != CriticState::kGlobal)
    return Status::Error("ppo.critic_state=" + Name(ppo.critic_state) +
                         " is a setting of the MLP critic (mlp-mappo), not of tag-mappo");
  if (tag && ppo.critic_input_norm)
    return Status::Error(
        "ppo.critic_input_norm=true is a setting of the MLP critic (mlp-mappo), not of tag-mappo");
  return Status::Ok();
}

struct TrainingSession::Impl {
  SessionOptions opt;
  PpoConfig ppo;
  std::unique_ptr<MappoLearner> learner;
  std::optional<RolloutBuilder> builder;
  RunBook book;
  // Between BeginUpdate and FinishUpdate: the update's statistics so far.
  bool update_pending = false;
  UpdateStats pending_stats;
  int pending_episodes = 0;
};

TrainingSession::TrainingSession() : impl_(new Impl) {}
TrainingSession::~TrainingSession() = default;

StatusOr<std::unique_ptr<TrainingSession>> TrainingSession::Open(const SessionOptions& opt,
                                                                 const rollout::EnvSpec& spec,
                                                                 PpoConfig ppo) {
  StatusOr<CriticArch> critic = CriticForMethod(opt.method);
  if (!critic.ok()) return critic.status();
  if (opt.num_envs < 1) return Status::Error("num_envs must be at least 1");
  ppo.critic = *critic;
  if (Status v = CheckCriticSettings(ppo); !v.ok()) return v;
  UseOneThread();

  std::unique_ptr<TrainingSession> s(new TrainingSession);
  Impl& m = *s->impl_;
  m.opt = opt;
  m.ppo = ppo;
  const int K = spec.num_agents;
  if (Status s = PolicyArch::OfKind(Name(ppo.actor), spec.obs_dim, spec.num_actions).status(); !s.ok())
    return Status::Error("ppo.actor: " + s.message());
  m.learner = std::make_unique<MappoLearner>(
      ppo, spec.obs_dim, spec.num_actions, EgoDim(K, spec.obs_dim, spec.state_dim),
      rollout::CriticGraphLayout::Slots(K), rollout::CriticGraphLayout::kNeighbourDim,
      FlatDim(K, spec.obs_dim, spec.state_dim), opt.seed);
  m.builder.emplace(ppo.critic, spec.episode_slots, opt.num_envs, K, spec.obs_dim, spec.state_dim,
                    CriticView{.in_range = ppo.critic_neighbours == CriticNeighbours::kInRange,
                               .agent_specific = ppo.critic_state == CriticState::kAgentSpecific});
  Status st = m.book.Open(
      opt, PpoConfigYaml(ppo), [&](const std::string& path) { return m.learner->Load(path, "trainer"); },
      "update,episodes_done,policy_version,policy_loss,value_loss,entropy,approx_kl,"
      "clip_fraction,entropy_coef,actor_lr,samples,late_samples,explained_variance,"
      "explained_variance_after_failure,explained_variance_mc,explained_variance_mc_after_failure,"
      "attention_entropy,present_neighbours,hover_share,"
      "env_steps_per_s,wall_time_s");
  if (!st.ok()) return st;
  return s;
}

int64_t TrainingSession::episodes_done() const { return impl_->book.episodes_done(); }
int64_t TrainingSession::update() const { return impl_->book.update(); }
bool TrainingSession::resumed() const { return impl_->book.resumed(); }
uint64_t TrainingSession::policy_version() const { return impl_->learner->policy_version(); }
PolicyWeights TrainingSession::Policy() const { return impl_->learner->ExportPolicy(); }

Status TrainingSession::Checkpoint() {
  Impl& m = *impl_;
  return m.book.Checkpoint(
      [&](const std::string& path, const std::string& json) {
        m.learner->Save(path, "trainer", json);
      },
      3, m.learner->ExportPolicy());
}

Status TrainingSession::StillHoldsRunFolder() const { return impl_->book.StillHeld(); }

void TrainingSession::BeginRollout() { impl_->builder->Reset(); }

void TrainingSession::AddRow(int t, int first_env, const rollout::StepRecord& rec) {
  impl_->builder->AddRow(t, first_env, rec);
}

StatusOr<TrainReport> TrainingSession::Update(std::vector<rollout::EpisodeRow> rows,
                                              uint64_t behaviour_version, double rollout_s) {
  StatusOr<TrainReport> rep = BeginUpdate(std::move(rows), behaviour_version, rollout_s);
  if (!rep.ok()) return rep;
  if (Status s = FinishUpdate(&*rep); !s.ok()) return s;
  return rep;
}

StatusOr<TrainReport> TrainingSession::BeginUpdate(std::vector<rollout::EpisodeRow> rows,
                                                   uint64_t behaviour_version, double rollout_s) {
  Impl& m = *impl_;
  if (m.update_pending) return Status::Error("BeginUpdate before the last update was finished");
  const Rollout& rollout = m.builder->rollout();
  const auto t0 = std::chrono::steady_clock::now();
  const double progress = static_cast<double>(m.book.episodes_done()) / m.opt.episodes;
  m.pending_stats = m.learner->BeginUpdate(rollout, progress);
  m.update_pending = true;
  m.pending_episodes = static_cast<int>(rows.size());
  const UpdateStats& st = m.pending_stats;
  TrainReport rep;
  rep.update_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (Status s = m.book.RecordUpdate(rows, behaviour_version, &rep); !s.ok()) return s;
  rep.policy_version = m.learner->policy_version();
  rep.policy_loss = st.policy_loss;
  rep.entropy = st.entropy;
  rep.rollout_s = rollout_s;
  return rep;
}

Status TrainingSession::FinishUpdate(TrainReport* rep) {
  Impl& m = *impl_;
  if (!m.update_pending) return Status::Error("FinishUpdate without BeginUpdate");
  const auto t0 = std::chrono::steady_clock::now();
  UpdateStats& st = m.pending_stats;
  m.learner->FinishUpdate(&st);
  m.update_pending = false;
  // The update's time: its first half and what the caller waited here.
  rep->update_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Rollout& rollout = m.builder->rollout();
  const int n = m.pending_episodes;
  rep->value_loss = st.value_loss;
  rep->seconds_per_episode = n ? (rep->rollout_s + rep->update_s) / n : 0;
  rep->env_steps_per_s =
      static_cast<double>(rollout.T) * rollout.E * rollout.K / (rep->rollout_s + rep->update_s);
  rep->wall_time_s = m.book.Wall();
  // A diagnostic that does not apply (no failure in the update, an MLP
  // critic) is an empty field.
  auto opt_num = [](double v) {
    std::ostringstream os;
    if (!std::isnan(v)) os << v;
    return os.str();
  };
  std::ostringstream row;
  row << rep->update << ',' << rep->episodes_done << ',' << rep->policy_version
                     << ',' << st.policy_loss << ',' << st.value_loss << ',' << st.entropy << ','
                     << st.approx_kl << ',' << st.clip_fraction << ',' << st.entropy_coef << ','
                     << st.actor_lr << ',' << st.samples << ',' << st.late_samples << ','
                     << opt_num(st.explained_variance) << ','
                     << opt_num(st.explained_variance_after_failure) << ','
                     << opt_num(st.explained_variance_mc) << ','
                     << opt_num(st.explained_variance_mc_after_failure) << ','
                     << opt_num(st.attention_entropy) << ',' << opt_num(st.present_neighbours)
                     << ',' << st.hover_share << ',' << rep->env_steps_per_s << ','
                     << rep->wall_time_s << '\n';
  if (Status s = m.book.WriteTrainRow(row.str()); !s.ok()) return s;
  if (m.book.SnapshotDue())
    if (Status s = m.book.WriteSnapshot(m.learner->ExportPolicy()); !s.ok()) return s;
  if (m.book.CheckpointDue())
    if (Status s = Checkpoint(); !s.ok()) return s;
  return Status::Ok();
}

}  // namespace tag::learn
