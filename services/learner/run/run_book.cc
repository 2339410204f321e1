#include "services/learner/run/run_book.h"

#include <fstream>

#include <nlohmann/json.hpp>

#include "services/learner/run/checkpoint_files.h"
#include "services/learner/run/session.h"

namespace tag::learn {

namespace fs = std::filesystem;

namespace {

// Rewrites train.csv (atomically) with its header and the rows of updates
// 1..last; the first column is the update.
Status KeepUpdatesUpTo(const fs::path& train, int64_t last) {
  std::ifstream in(train);
  if (!in) return Status::Error("cannot read '" + train.string() + "'");
  const fs::path tmp = train.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    std::string line;
    bool first = true;
    while (std::getline(in, line)) {
      if (first) {
        out << line << "\n";  // the header
        first = false;
        continue;
      }
      const size_t comma = line.find(',');
      int64_t update = 0;
      try {
        update = std::stoll(line.substr(0, comma));
      } catch (const std::exception&) {
        continue;  // a torn last line
      }
      if (update <= last) out << line << "\n";
    }
    if (!out) return Status::Error("cannot write '" + tmp.string() + "'");
  }
  std::error_code ec;
  fs::rename(tmp, train, ec);
  if (ec) return Status::Error("cannot replace '" + train.string() + "': " + ec.message());
  return Status::Ok();
}

}  // namespace

Status RunBook::Open(const SessionOptions& opt, const std::string& learner_yaml,
                     const std::function<std::string(const std::string& path)>& load,
                     const std::string& train_header) {
  method_ = opt.method;
  scenario_ = opt.scenario;
  run_dir_ = opt.run_dir;
  seed_ = opt.seed;
  total_episodes_ = opt.episodes;
  checkpoint_every_ = opt.checkpoint_every;
  snapshots_ = opt.snapshots;
  if (run_dir_.empty()) return Status::Error("a run folder is needed");
  StatusOr<RunFence> fence = RunFence::Claim(run_dir_);
  if (!fence.ok()) return fence.status();
  fence_.emplace(std::move(*fence));
  // Resume from the newest readable checkpoint; an unreadable one (never
  // ours: checkpoints are renamed into place) is set aside, not deleted.
  for (const fs::path& p : CheckpointsNewestFirst(fs::path(run_dir_) / "checkpoints")) {
    try {
      const auto j = nlohmann::json::parse(load(p.string()));
      episodes_done_ = j.at("episodes_done");
      update_ = j.at("update");
      wall_offset_ = j.at("wall_time_s");
      resumed_ = true;
      break;
    } catch (const std::exception&) {
      SetAsideCheckpoint(p);
    }
  }
  StatusOr<envsim::RunFolder> folder = envsim::RunFolder::Open(run_dir_, resumed_);
  if (!folder.ok()) return folder.status();
  folder_.emplace(std::move(*folder));
  if (resumed_) {
    if (Status st = folder_->TruncateEpisodesFrom(episodes_done_); !st.ok()) return st;
  } else {
    if (Status st = folder_->WriteConfig(opt.config_yaml + "# learner\n" + learner_yaml); !st.ok())
      return st;
  }
  const fs::path train = fs::path(run_dir_) / "train.csv";
  // A learner killed after writing an update's row but before its
  // checkpoint redoes that update: keep only the rows the checkpoint holds
  // (update <= its count), as metrics.csv keeps its episodes.
  if (resumed_ && fs::exists(train)) {
    if (Status st = KeepUpdatesUpTo(train, update_); !st.ok()) return st;
  }
  const bool header = !resumed_ || !fs::exists(train);
  train_csv_.open(train, resumed_ ? std::ios::app : std::ios::trunc);
  if (!train_csv_) return Status::Error("cannot write '" + train.string() + "'");
  if (header) train_csv_ << train_header << "\n";
  return Status::Ok();
}

RunBook::~RunBook() {
  if (fence_) fence_->Release();
}

Status RunBook::StillHeld() const {
  if (!fence_) return Status::Error("the run folder is not open");
  return fence_->Check();
}

Status RunBook::WriteTrainRow(const std::string& line) {
  if (Status s = StillHeld(); !s.ok()) return s;
  train_csv_ << line << std::flush;
  if (!train_csv_) return Status::Error("cannot write '" + run_dir_ + "/train.csv'");
  return Status::Ok();
}

double RunBook::Wall() const {
  return wall_offset_ +
         std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

Status RunBook::RecordUpdate(std::vector<rollout::EpisodeRow>& rows, uint64_t behaviour_version,
                             TrainReport* rep) {
  if (Status s = StillHeld(); !s.ok()) return s;
  const int n = static_cast<int>(rows.size());
  for (int e = 0; e < n; ++e) {
    rollout::EpisodeRow& row = rows[e];
    row.episode = episodes_done_ + e;
    row.method = method_;
    row.scenario = scenario_;
    row.seed = seed_;
    row.policy_version = static_cast<int64_t>(behaviour_version);
    row.wall_time_s = Wall();
    if (Status s = folder_->AppendEpisode(row); !s.ok()) return s;
    rep->reward += row.reward / n;
    rep->coverage += row.coverage / n;
  }
  episodes_before_update_ = episodes_done_;
  episodes_done_ += n;
  ++update_;
  rep->episodes_done = episodes_done_;
  rep->episodes_total = total_episodes_;
  rep->update = update_;
  return Status::Ok();
}

bool RunBook::Done() const { return episodes_done_ >= total_episodes_; }
bool RunBook::CheckpointDue() const { return Done() || update_ % checkpoint_every_ == 0; }

bool RunBook::SnapshotDue() const {
  if (snapshots_ <= 0) return false;
  // Point j (1..snapshots) lies at episode ceil(j * total / snapshots); the
  // update crossed one if it took episodes_done over it.
  for (int j = 1; j <= snapshots_; ++j) {
    const int64_t point = (j * total_episodes_ + snapshots_ - 1) / snapshots_;
    if (episodes_before_update_ < point && episodes_done_ >= point) return true;
  }
  return false;
}

Status RunBook::WriteSnapshot(const PolicyWeights& policy) const {
  if (Status s = StillHeld(); !s.ok()) return s;
  const fs::path dir = fs::path(run_dir_) / "policies";
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Status::Error("cannot create '" + dir.string() + "': " + ec.message());
  return WritePolicyBlobFile(
      (dir / ("policy-" + std::to_string(episodes_done_) + ".tagw")).string(), policy);
}

Status RunBook::Checkpoint(
    const std::function<void(const std::string& path, const std::string& json)>& save,
    size_t keep, const PolicyWeights& policy) {
  if (Status s = StillHeld(); !s.ok()) return s;
  const fs::path dir = fs::path(run_dir_) / "checkpoints";
  std::error_code ec;
  fs::create_directories(dir, ec);
  const nlohmann::json j = {{"episodes_done", episodes_done_},
                            {"update", update_},
                            {"wall_time_s", Wall()},
                            {"method", method_}};
  const fs::path p = CheckpointPath(dir, episodes_done_);
  try {
    save(p.string(), j.dump());
  } catch (const std::exception& e) {
    return Status::Error("cannot write checkpoint '" + p.string() + "': " + e.what());
  }
  KeepNewestCheckpoints(dir, keep);
  // The weights alone, for evaluation runs (envsim run --policy).
  return WritePolicyFile(run_dir_, policy);
}

}  // namespace tag::learn
