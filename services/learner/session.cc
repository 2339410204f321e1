#include "services/learner/session.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "services/learner/checkpoint_files.h"
#include "services/learner/mappo.h"
#include "services/learner/qmix_session.h"

namespace tag::learn {

namespace fs = std::filesystem;

StatusOr<std::unique_ptr<LearnerSession>> OpenSession(const SessionOptions& opt,
                                                      const envsim::EnvSpec& spec,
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

StatusOr<std::string> CriticForMethod(const std::string& method) {
  if (method == "tag-mappo") return std::string("tag");
  if (method == "mlp-mappo") return std::string("mlp");
  return Status::Error("unknown method '" + method + "' (expected tag-mappo or mlp-mappo)");
}

struct TrainingSession::Impl {
  SessionOptions opt;
  PpoConfig ppo;
  std::unique_ptr<MappoLearner> learner;
  std::optional<RolloutBuilder> builder;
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

TrainingSession::TrainingSession() : impl_(new Impl) {}
TrainingSession::~TrainingSession() = default;

StatusOr<std::unique_ptr<TrainingSession>> TrainingSession::Open(const SessionOptions& opt,
                                                                 const envsim::EnvSpec& spec,
                                                                 PpoConfig ppo) {
  StatusOr<std::string> critic = CriticForMethod(opt.method);
  if (!critic.ok()) return critic.status();
  if (opt.run_dir.empty()) return Status::Error("a run folder is needed");
  ppo.critic = *critic;
  ppo.total_episodes = opt.episodes;
  UseOneThread();

  std::unique_ptr<TrainingSession> s(new TrainingSession);
  Impl& m = *s->impl_;
  m.opt = opt;
  m.ppo = ppo;
  const int K = spec.num_agents;
  m.learner = std::make_unique<MappoLearner>(
      ppo, MlpArch::Actor(spec.obs_dim, spec.num_actions, ppo.actor_hidden), EgoDim(spec.obs_dim),
      envsim::CriticGraphLayout::Slots(K), envsim::CriticGraphLayout::kNeighbourDim,
      FlatDim(K, spec.obs_dim, spec.state_dim), opt.seed);
  if (opt.num_envs < 1) return Status::Error("num_envs must be at least 1");
  m.builder.emplace(ppo.critic, spec.episode_slots, opt.num_envs, K, spec.obs_dim, spec.state_dim);

  // Resume from the newest readable checkpoint; an unreadable one (never
  // ours: checkpoints are renamed into place) is set aside, not deleted.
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
    Status st = m.folder->TruncateEpisodesFrom(m.episodes_done);
    if (!st.ok()) return st;
  } else if (!opt.config_yaml.empty()) {
    Status st = m.folder->WriteConfig(opt.config_yaml);
    if (!st.ok()) return st;
  }
  const fs::path train = fs::path(opt.run_dir) / "train.csv";
  const bool header = !m.resumed || !fs::exists(train);
  m.train_csv.open(train, m.resumed ? std::ios::app : std::ios::trunc);
  if (!m.train_csv) return Status::Error("cannot write '" + train.string() + "'");
  if (header)
    m.train_csv << "update,episodes_done,policy_version,policy_loss,value_loss,entropy,"
                   "approx_kl,clip_fraction,entropy_coef,actor_lr,samples,env_steps_per_s,"
                   "wall_time_s\n";
  return s;
}

int64_t TrainingSession::episodes_done() const { return impl_->episodes_done; }
int64_t TrainingSession::update() const { return impl_->update; }
bool TrainingSession::resumed() const { return impl_->resumed; }
const std::string& TrainingSession::critic() const { return impl_->ppo.critic; }
uint64_t TrainingSession::policy_version() const { return impl_->learner->policy_version(); }
PolicyWeights TrainingSession::Policy() const { return impl_->learner->ExportPolicy(); }
std::mt19937_64& TrainingSession::rng() { return impl_->learner->rng(); }
double TrainingSession::wall_time_s() const { return impl_->Wall(); }

Status TrainingSession::Checkpoint() {
  Impl& m = *impl_;
  const nlohmann::json j = {{"episodes_done", m.episodes_done},
                            {"update", m.update},
                            {"wall_time_s", m.Wall()},
                            {"method", m.opt.method}};
  std::error_code ec;
  fs::create_directories(m.CheckpointDir(), ec);
  const fs::path p = CheckpointPath(m.CheckpointDir(), m.episodes_done);
  try {
    m.learner->Save(p.string(), "trainer", j.dump());
  } catch (const std::exception& e) {
    return Status::Error("cannot write checkpoint '" + p.string() + "': " + e.what());
  }
  KeepNewestCheckpoints(m.CheckpointDir(), 3);
  // The weights alone, for evaluation runs (envsim run --policy).
  return WritePolicyFile(m.opt.run_dir, m.learner->ExportPolicy());
}

void TrainingSession::BeginRollout() { impl_->builder->Reset(); }

void TrainingSession::AddRow(int t, int first_env, const envsim::StepRecord& rec) {
  impl_->builder->AddRow(t, first_env, rec);
}

StatusOr<TrainReport> TrainingSession::Update(std::vector<envsim::EpisodeRow> rows,
                                              uint64_t behaviour_version, double rollout_s) {
  Impl& m = *impl_;
  const Rollout& rollout = m.builder->rollout();
  const auto t0 = std::chrono::steady_clock::now();
  const double progress = static_cast<double>(m.episodes_done) / m.opt.episodes;
  const UpdateStats st = m.learner->Update(rollout, progress);
  ++m.update;

  TrainReport rep;
  const int n = static_cast<int>(rows.size());
  for (int e = 0; e < n; ++e) {
    envsim::EpisodeRow& row = rows[e];
    row.episode = m.episodes_done + e;
    row.method = m.opt.method;
    row.scenario = m.opt.scenario;
    row.seed = m.opt.seed;
    row.policy_version = static_cast<int64_t>(behaviour_version);
    row.wall_time_s = m.Wall();
    Status s = m.folder->AppendEpisode(row);
    if (!s.ok()) return s;
    rep.reward += row.reward / n;
    rep.coverage += row.coverage / n;
  }
  m.episodes_done += n;
  const double update_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rep.episodes_done = m.episodes_done;
  rep.episodes_total = m.opt.episodes;
  rep.update = m.update;
  rep.policy_version = m.learner->policy_version();
  rep.policy_loss = st.policy_loss;
  rep.value_loss = st.value_loss;
  rep.entropy = st.entropy;
  rep.rollout_s = rollout_s;
  rep.update_s = update_s;
  rep.seconds_per_episode = n ? (rollout_s + update_s) / n : 0;
  rep.env_steps_per_s =
      static_cast<double>(rollout.T) * rollout.E * rollout.K / (rollout_s + update_s);
  rep.wall_time_s = m.Wall();
  m.train_csv << m.update << ',' << m.episodes_done << ',' << rep.policy_version << ','
              << st.policy_loss << ',' << st.value_loss << ',' << st.entropy << ','
              << st.approx_kl << ',' << st.clip_fraction << ',' << st.entropy_coef << ','
              << st.actor_lr << ',' << st.samples << ',' << rep.env_steps_per_s << ','
              << rep.wall_time_s << '\n'
              << std::flush;
  if (m.episodes_done >= m.opt.episodes || m.update % m.opt.checkpoint_every == 0) {
    Status s = Checkpoint();
    if (!s.ok()) return s;
  }
  return rep;
}

}  // namespace tag::learn
