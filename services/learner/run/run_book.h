// RunBook: the bookkeeping every LearnerSession shares (MAPPO and QMIX): the
// resume from the newest readable checkpoint, the run folder (config.yaml,
// metrics.csv cut back to the checkpoint, train.csv), the episode counter,
// the wall clock across restarts, the rows stamped into metrics.csv, and the
// checkpoint files with policy.tagw.  The learner's own state is saved and
// loaded by the callbacks.  The folder is claimed first (RunFence): every
// write checks that it is still this learner's, and writes nothing if a
// later learner (a standby that took over) holds it.
#ifndef SERVICES_LEARNER_RUN_RUN_BOOK_H_
#define SERVICES_LEARNER_RUN_RUN_BOOK_H_

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/policy.h"
#include "common/status.h"
#include "services/envsim/run/run_record.h"
#include "services/learner/run/run_fence.h"

namespace tag::learn {

struct SessionOptions;
struct TrainReport;

class RunBook {
 public:
  RunBook() = default;
  RunBook(const RunBook&) = delete;
  RunBook& operator=(const RunBook&) = delete;
  ~RunBook();  // releases the folder (a clean end): the next learner need not wait

  // Claims the run folder (waiting RunFence::kTakeoverGrace when taking it
  // from a learner that did not release it), loads the newest checkpoint that `load` reads (it returns the JSON the
  // checkpoint was saved with; an unreadable file is set aside), opens the
  // run folder and train.csv (with `train_header` when new).  A fresh run's
  // config.yaml is opt.config_yaml followed by `learner_yaml`, the learner's
  // own resolved settings.
  Status Open(const SessionOptions& opt, const std::string& learner_yaml,
              const std::function<std::string(const std::string& path)>& load,
              const std::string& train_header);

  int64_t episodes_done() const { return episodes_done_; }
  int64_t update() const { return update_; }
  bool resumed() const { return resumed_; }
  double Wall() const;
  // Ok while the run folder is still this learner's (RunFence::Check).
  Status StillHeld() const;
  // Appends one line (with its newline) to train.csv.
  Status WriteTrainRow(const std::string& line);

  // Numbers `rows` from episodes_done, stamps method, scenario, seed,
  // behaviour version and wall time, appends them, adds their mean reward
  // and coverage to `rep`, and counts the update.
  Status RecordUpdate(std::vector<rollout::EpisodeRow>& rows, uint64_t behaviour_version,
                      TrainReport* rep);
  // True when the update just recorded must be checkpointed (due, or done).
  bool CheckpointDue() const;
  bool Done() const;
  // True when the update just recorded crossed one of the run's evaluation
  // points (SessionOptions::snapshots of them, evenly spaced in episodes; the
  // last is the end): its policy is then kept as
  // policies/policy-<episodes_done>.tagw for greedy evaluation apart from
  // training (deploy/study/experiments.py).
  bool SnapshotDue() const;
  Status WriteSnapshot(const PolicyWeights& policy) const;

  // Writes checkpoints/ckpt-<episodes>.pt with `save(path, json)`, keeps the
  // newest `keep`, and writes policy.tagw.
  Status Checkpoint(const std::function<void(const std::string& path, const std::string& json)>& save,
                    size_t keep, const PolicyWeights& policy);

 private:
  std::string method_, scenario_, run_dir_;
  uint64_t seed_ = 0;
  int64_t total_episodes_ = 0, checkpoint_every_ = 1;
  int snapshots_ = 0;
  int64_t episodes_before_update_ = 0;  // episodes_done_ before the update just recorded
  std::optional<RunFence> fence_;
  std::optional<envsim::RunFolder> folder_;
  std::ofstream train_csv_;
  int64_t episodes_done_ = 0, update_ = 0;
  double wall_offset_ = 0;
  bool resumed_ = false;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_RUN_RUN_BOOK_H_
