// Run records: the files every run writes (docs/outputs.md).
//
// EpisodeAccumulator sums one environment's slots into a metrics.csv row;
// RunFolder creates runs/<name>/ with config.yaml, metrics.csv, trace.csv,
// checkpoints/ and logs/, and appends rows (flushed at once, so an
// interrupted run keeps every finished episode).
#ifndef SERVICES_ENVSIM_RUN_RUN_RECORD_H_
#define SERVICES_ENVSIM_RUN_RUN_RECORD_H_

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "common/rollout/episode_row.h"
#include "common/status.h"
#include "services/envsim/env/network_env.h"

namespace tag::envsim {

class EpisodeAccumulator {
 public:
  void Add(const StepResult& r);
  // Means over the slots added; totals for reward and handoffs.
  rollout::EpisodeRow Finish() const;
  int slots() const { return slots_; }

 private:
  int slots_ = 0;
  double reward_ = 0, coverage_ = 0, jain_ = 0, ee_ = 0, sum_rate_ = 0, min_rate_ = 0;
  double distance_m_ = 0;
  int64_t handoffs_ = 0, separations_ = 0;
  int alive_end_ = 0;
};

class RunFolder {
 public:
  // Creates `dir` (and checkpoints/, logs/).  With `append`, existing CSVs are
  // kept and extended (a resumed run); otherwise they are started anew.
  static StatusOr<RunFolder> Open(const std::string& dir, bool append = false);

  const std::string& dir() const { return dir_; }
  Status WriteConfig(const std::string& yaml) const;  // config.yaml, atomically
  Status AppendEpisode(const rollout::EpisodeRow& row);
  // Drops metrics.csv rows of episode >= `from` (a resumed run redoes them),
  // rewriting the file atomically.
  Status TruncateEpisodesFrom(int64_t from);
  // One trace.csv row for a slot of `env` just stepped.  `alive_in_slot`
  // (per UAV) is who served in that slot: after Step, env already shows a
  // failure due at the next slot.
  Status AppendTrace(int64_t episode, const std::string& method, const std::string& scenario,
                     uint64_t seed, const StepResult& r, const UavNetworkEnv& env,
                     const std::vector<uint8_t>& alive_in_slot);

  // users.csv rows (episode, slot, user, x_m, y_m, serving_node) of every
  // user after a slot of `env` (the resilience map).
  Status AppendUsers(int64_t episode, int slot, const UavNetworkEnv& env);

  static std::string MetricsHeader();
  static std::string TraceHeader(int num_uavs);

 private:
  std::string dir_;
  bool append_ = false;
  std::ofstream metrics_, trace_, users_;
  int trace_uavs_ = -1;
};

// The default run name: method, scenario, seed and a UTC timestamp.
std::string DefaultRunName(const std::string& method, const std::string& scenario, uint64_t seed);

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_RUN_RUN_RECORD_H_
