// EpisodeRow: one episode's metrics as a run records them (a metrics.csv
// row, docs/outputs.md), filled by the simulator, carried to the learner in
// EpisodeMetrics messages, written by whoever keeps the run folder.
#ifndef COMMON_ROLLOUT_EPISODE_ROW_H_
#define COMMON_ROLLOUT_EPISODE_ROW_H_

#include <cstdint>
#include <string>

namespace tag::rollout {

struct EpisodeRow {
  int64_t episode = 0;
  std::string method, scenario, phase;
  uint64_t seed = 0;
  double reward = 0, coverage = 0, jain = 0;
  int64_t handoffs = 0;
  double energy_efficiency_bps_per_w = 0, sum_rate_bps = 0, min_rate_bps = 0;
  int alive_uavs_end = 0;
  int64_t policy_version = 0;
  double wall_time_s = 0;
  int slots = 0;
  int64_t separations = 0;
  double uav_distance_m = 0;  // distance flown in the episode, mean over UAVs
};

}  // namespace tag::rollout

#endif  // COMMON_ROLLOUT_EPISODE_ROW_H_
