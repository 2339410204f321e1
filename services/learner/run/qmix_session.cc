#include "services/learner/run/qmix_session.h"

#include <chrono>
#include <sstream>

#include "services/learner/qmix/qmix.h"
#include "services/learner/run/run_book.h"

namespace tag::learn {

struct QmixSession::Impl {
  SessionOptions opt;
  QmixConfig cfg;
  int T = 0, K = 0;
  std::unique_ptr<QmixLearner> learner;
  RunBook book;
};

QmixSession::QmixSession() : impl_(new Impl) {}
QmixSession::~QmixSession() = default;

StatusOr<std::unique_ptr<QmixSession>> QmixSession::Open(const SessionOptions& opt,
                                                         const rollout::EnvSpec& spec,
                                                         const QmixConfig& cfg) {
  if (opt.method != "qmix") return Status::Error("a QMIX session runs method qmix only");
  if (opt.num_envs < 1) return Status::Error("num_envs must be at least 1");
  if (opt.num_envs > cfg.replay_episodes)
    return Status::Error("qmix.replay_episodes (" + std::to_string(cfg.replay_episodes) +
                         ") must hold at least one iteration's " + std::to_string(opt.num_envs) +
                         " episodes");
  UseOneThread();
  std::unique_ptr<QmixSession> s(new QmixSession);
  Impl& m = *s->impl_;
  m.opt = opt;
  m.cfg = cfg;
  m.T = spec.episode_slots;
  m.K = spec.num_agents;
  m.learner = std::make_unique<QmixLearner>(cfg, spec.num_agents, spec.obs_dim, spec.num_actions,
                                            spec.state_dim, spec.episode_slots, opt.seed);
  Status st = m.book.Open(
      opt, QmixConfigYaml(cfg), [&](const std::string& path) { return m.learner->Load(path, "trainer"); },
      "update,episodes_done,policy_version,td_loss,q_tot,grad_norm,epsilon,gradient_steps,"
      "replay_episodes,env_steps_per_s,wall_time_s");
  if (!st.ok()) return st;
  return s;
}

int64_t QmixSession::episodes_done() const { return impl_->book.episodes_done(); }
int64_t QmixSession::update() const { return impl_->book.update(); }
bool QmixSession::resumed() const { return impl_->book.resumed(); }
uint64_t QmixSession::policy_version() const { return impl_->learner->policy_version(); }
PolicyWeights QmixSession::Policy() const { return impl_->learner->ExportPolicy(); }

double QmixSession::exploration_epsilon() const {
  const double progress = static_cast<double>(impl_->book.episodes_done()) / impl_->opt.episodes;
  // Never 0 while training: 0 would mean "sample the softmax" to an actor.
  return std::max(1e-6, impl_->learner->Epsilon(progress));
}

void QmixSession::BeginRollout() { impl_->learner->replay().BeginEpisodes(impl_->opt.num_envs); }

void QmixSession::AddRow(int t, int first_env, const rollout::StepRecord& rec) {
  impl_->learner->replay().AddRow(t, first_env, rec);
}

Status QmixSession::Save(bool with_replay) {
  Impl& m = *impl_;
  return m.book.Checkpoint(
      [&](const std::string& path, const std::string& json) {
        m.learner->Save(path, "trainer", json, with_replay);
      },
      2, m.learner->ExportPolicy());  // two: each holds the replay buffer
}

Status QmixSession::Checkpoint() { return Save(/*with_replay=*/true); }
Status QmixSession::StillHoldsRunFolder() const { return impl_->book.StillHeld(); }

StatusOr<TrainReport> QmixSession::Update(std::vector<rollout::EpisodeRow> rows,
                                          uint64_t behaviour_version, double rollout_s) {
  Impl& m = *impl_;
  const double epsilon = exploration_epsilon();
  const auto t0 = std::chrono::steady_clock::now();
  const QmixStats st = m.learner->Train(m.cfg.gradient_steps);
  const double update_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  TrainReport rep;
  if (Status s = m.book.RecordUpdate(rows, behaviour_version, &rep); !s.ok()) return s;
  const int n = static_cast<int>(rows.size());
  rep.policy_version = m.learner->policy_version();
  rep.qmix.td_loss = st.loss;
  rep.qmix.epsilon = epsilon;
  rep.rollout_s = rollout_s;
  rep.update_s = update_s;
  rep.seconds_per_episode = n ? (rollout_s + update_s) / n : 0;
  rep.env_steps_per_s = static_cast<double>(m.T) * n * m.K / (rollout_s + update_s);
  rep.wall_time_s = m.book.Wall();
  std::ostringstream row;
  row << rep.update << ',' << rep.episodes_done << ',' << rep.policy_version << ','
                     << st.loss << ',' << st.q_tot << ',' << st.grad_norm << ',' << epsilon << ','
                     << st.steps << ',' << m.learner->replay().episodes() << ','
                     << rep.env_steps_per_s << ',' << rep.wall_time_s << '\n';
  if (Status s = m.book.WriteTrainRow(row.str()); !s.ok()) return s;
  if (m.book.SnapshotDue())
    if (Status s = m.book.WriteSnapshot(m.learner->ExportPolicy()); !s.ok()) return s;
  // A finished run is never resumed: its last checkpoint needs no replay.
  if (m.book.CheckpointDue())
    if (Status s = Save(/*with_replay=*/!m.book.Done()); !s.ok()) return s;
  return rep;
}

}  // namespace tag::learn
