#include "services/learner/qmix_session.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "services/learner/checkpoint_files.h"
#include "services/learner/qmix.h"

namespace tag::learn {

namespace fs = std::filesystem;

struct QmixSession::Impl {
  SessionOptions opt;
  QmixConfig cfg;
  int T = 0, K = 0;
  std::unique_ptr<QmixLearner> learner;
  std::optional<envsim::RunFolder> folder;
  std::ofstream train_csv;
  int64_t episodes_done = 0, update = 0;
  double wall_offset = 0;
  bool resumed = false;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();

  double Wall() const {
    return wall_offset +
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  fs::path CheckpointDir() const { return fs::path(opt.run_dir) / "checkpoints"; }
};

QmixSession::QmixSession() : impl_(new Impl) {}
QmixSession::~QmixSession() = default;

StatusOr<std::unique_ptr<QmixSession>> QmixSession::Open(const SessionOptions& opt,
                                                         const envsim::EnvSpec& spec,
                                                         const QmixConfig& cfg) {
  if (opt.method != "qmix") return Status::Error("a QMIX session runs method qmix only");
  if (opt.run_dir.empty()) return Status::Error("a run folder is needed");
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
  for (const fs::path& p : CheckpointsNewestFirst(m.CheckpointDir())) {
    try {
      const auto j = nlohmann::json::parse(m.learner->Load(p.string(), "trainer"));
      m.episodes_done = j.at("episodes_done");
      m.update = j.at("update");
      m.wall_offset = j.at("wall_time_s");
      m.resumed = true;
      break;
    } catch (const std::exception&) {
      SetAsideCheckpoint(p);
    }
  }
  StatusOr<envsim::RunFolder> folder = envsim::RunFolder::Open(opt.run_dir, m.resumed);
  if (!folder.ok()) return folder.status();
  m.folder.emplace(std::move(*folder));
  if (m.resumed) {
    if (Status st = m.folder->TruncateEpisodesFrom(m.episodes_done); !st.ok()) return st;
  } else if (!opt.config_yaml.empty()) {
    if (Status st = m.folder->WriteConfig(opt.config_yaml); !st.ok()) return st;
  }
  const fs::path train = fs::path(opt.run_dir) / "train.csv";
  const bool header = !m.resumed || !fs::exists(train);
  m.train_csv.open(train, m.resumed ? std::ios::app : std::ios::trunc);
  if (!m.train_csv) return Status::Error("cannot write '" + train.string() + "'");
  if (header)
    m.train_csv << "update,episodes_done,policy_version,td_loss,q_tot,grad_norm,epsilon,"
                   "gradient_steps,replay_episodes,env_steps_per_s,wall_time_s\n";
  return s;
}

int64_t QmixSession::episodes_done() const { return impl_->episodes_done; }
int64_t QmixSession::update() const { return impl_->update; }
bool QmixSession::resumed() const { return impl_->resumed; }
uint64_t QmixSession::policy_version() const { return impl_->learner->policy_version(); }
PolicyWeights QmixSession::Policy() const { return impl_->learner->ExportPolicy(); }
std::mt19937_64& QmixSession::rng() { return impl_->learner->rng(); }

double QmixSession::exploration_epsilon() const {
  const double progress = static_cast<double>(impl_->episodes_done) / impl_->opt.episodes;
  // Never 0 while training: 0 would mean "sample the softmax" to an actor.
  return std::max(1e-6, impl_->learner->Epsilon(progress));
}

void QmixSession::BeginRollout() { impl_->learner->replay().BeginEpisodes(impl_->opt.num_envs); }

void QmixSession::AddRow(int t, int first_env, const envsim::StepRecord& rec) {
  impl_->learner->replay().AddRow(t, first_env, rec);
}

Status QmixSession::Save(bool with_replay) {
  Impl& m = *impl_;
  std::error_code ec;
  fs::create_directories(m.CheckpointDir(), ec);
  const nlohmann::json j = {{"episodes_done", m.episodes_done},
                            {"update", m.update},
                            {"wall_time_s", m.Wall()},
                            {"method", "qmix"}};
  const fs::path p = CheckpointPath(m.CheckpointDir(), m.episodes_done);
  try {
    m.learner->Save(p.string(), "trainer", j.dump(), with_replay);
  } catch (const std::exception& e) {
    return Status::Error("cannot write checkpoint '" + p.string() + "': " + e.what());
  }
  KeepNewestCheckpoints(m.CheckpointDir(), 2);  // each holds the replay buffer
  return WritePolicyFile(m.opt.run_dir, m.learner->ExportPolicy());
}

Status QmixSession::Checkpoint() { return Save(/*with_replay=*/true); }

StatusOr<TrainReport> QmixSession::Update(std::vector<envsim::EpisodeRow> rows,
                                          uint64_t behaviour_version, double rollout_s) {
  Impl& m = *impl_;
  const double epsilon = exploration_epsilon();
  const auto t0 = std::chrono::steady_clock::now();
  const QmixStats st = m.learner->Train(m.cfg.gradient_steps);
  const double update_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ++m.update;
  TrainReport rep;
  const int n = static_cast<int>(rows.size());
  for (int e = 0; e < n; ++e) {
    envsim::EpisodeRow& row = rows[e];
    row.episode = m.episodes_done + e;
    row.method = "qmix";
    row.scenario = m.opt.scenario;
    row.seed = m.opt.seed;
    row.policy_version = static_cast<int64_t>(behaviour_version);
    row.wall_time_s = m.Wall();
    if (Status s = m.folder->AppendEpisode(row); !s.ok()) return s;
    rep.reward += row.reward / n;
    rep.coverage += row.coverage / n;
  }
  m.episodes_done += n;
  rep.episodes_done = m.episodes_done;
  rep.episodes_total = m.opt.episodes;
  rep.update = m.update;
  rep.policy_version = m.learner->policy_version();
  rep.value_loss = st.loss;       // the TD loss
  rep.entropy = epsilon;          // QMIX explores by epsilon, not entropy
  rep.rollout_s = rollout_s;
  rep.update_s = update_s;
  rep.seconds_per_episode = n ? (rollout_s + update_s) / n : 0;
  rep.env_steps_per_s = static_cast<double>(m.T) * n * m.K / (rollout_s + update_s);
  rep.wall_time_s = m.Wall();
  m.train_csv << m.update << ',' << m.episodes_done << ',' << rep.policy_version << ','
              << st.loss << ',' << st.q_tot << ',' << st.grad_norm << ',' << epsilon << ','
              << st.steps << ',' << m.learner->replay().episodes() << ','
              << rep.env_steps_per_s << ',' << rep.wall_time_s << '\n'
              << std::flush;
  const bool done = m.episodes_done >= m.opt.episodes;
  if (done || m.update % m.opt.checkpoint_every == 0)
    if (Status s = Save(/*with_replay=*/!done); !s.ok()) return s;
  return rep;
}

}  // namespace tag::learn
