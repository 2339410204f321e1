// Snapshot evaluation: one deterministic slot from a JSON description
// (docs/model.md, "One slot, deterministic: envsim evaluate").  Shadowing is
// off and nothing is random; K_U and M are those of the snapshot.
//
//   {"scenario": "urban",
//    "uavs": [{"pos": [x, y, z], "vel": [vx, vy, vz], "alive": true}, ...],
//    "users": [[x, y], ...],
//    "prev_serving": [0, 2, ...]}      // optional
#ifndef SERVICES_ENVSIM_ENV_SNAPSHOT_H_
#define SERVICES_ENVSIM_ENV_SNAPSHOT_H_

#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/status.h"
#include "services/envsim/env/sim_config.h"

namespace tag::envsim {

struct Snapshot {
  std::string scenario;
  struct Uav {
    double pos_m[3];
    double vel_mps[3];
    bool alive;
  };
  std::vector<Uav> uavs;
  std::vector<std::array<double, 2>> users_m;
  std::vector<int> prev_serving;  // empty: no previous slot
  std::vector<std::string> ignored_keys;  // unknown keys (reported, not fatal)
};

// Parses and checks a snapshot against the geometry of `cfg` (area, corridor).
// Errors name the field, e.g. "uavs[2].pos[2]: 130 is outside the altitude
// corridor [80, 120]".
StatusOr<Snapshot> ParseSnapshot(const nlohmann::json& j, const SimConfig& cfg);

// Reads the file, picks the scenario's preset (then `config_path` overrides,
// if given), parses and evaluates.  The result has the spec's output keys.
StatusOr<nlohmann::json> EvaluateSnapshotFile(const std::string& snapshot_path,
                                              const std::string& config_path);

// Evaluates a parsed snapshot with the configuration `cfg`.
nlohmann::json EvaluateSnapshot(const Snapshot& snap, const SimConfig& cfg);

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_ENV_SNAPSHOT_H_
