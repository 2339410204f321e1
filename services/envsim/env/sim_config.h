// SimConfig: every parameter of the system model (docs/model.md), with its
// defaults.  `ScenarioPreset("suburban")` gives a scenario's defaults;
// `LoadSimConfig(file, overrides)` reads a YAML file whose optional
// `scenario:` key selects the preset that the file's other keys then override.
//
// Units are in the names: _m metres, _mps metres per second, _s seconds,
// _db / _dbm / _dbi decibels, _hz hertz, _w watts, _bps bit/s, _deg degrees.
#ifndef SERVICES_ENVSIM_ENV_SIM_CONFIG_H_
#define SERVICES_ENVSIM_ENV_SIM_CONFIG_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/config_schema.h"
#include "common/phases.h"
#include "common/status.h"
#include "services/envsim/model/channel_model.h"
#include "services/envsim/model/propulsion_model.h"
#include "services/envsim/model/slot_evaluator.h"
#include "services/envsim/model/uav_kinematics.h"
#include "services/envsim/model/user_mobility.h"

namespace tag::envsim {

struct AreaConfig {
  double size_m = 1000.0;  // the area D is [0, size_m]^2
};

struct GbsConfig {
  double x_m = 500.0;
  double y_m = 500.0;
  double height_m = 25.0;          // antenna height h_GBS
  double tx_power_dbm = 43.0;
  double antenna_gain_dbi = 0.0;
  double power_w = 20.0;           // P_GBS, constant
};

struct UavConfig {
  int count = 4;                   // K_U
  double min_altitude_m = 80.0;    // H_min
  double max_altitude_m = 120.0;   // H_max
  double start_radius_m = 100.0;   // take-off: uniform within this horizontal radius of the GBS
  double start_altitude_m = 100.0;
  double tx_power_dbm = 23.0;
  double main_lobe_gain_dbi = 10.0;
  double side_lobe_gain_dbi = -10.0;
  double half_beamwidth_deg = 45.0;  // Theta_B
  double comm_power_w = 5.0;         // P_comm
  double max_speed_mps = 30.0;       // V_max
  double inertia = 0.5;              // beta in v' = beta v + (1 - beta) v_target + eps
  double velocity_noise_std_mps = 0.5;
  double safety_distance_m = 10.0;   // d_safe
  double comm_range_m = 500.0;       // R_comm between UAVs
  // > 0: each episode flies a fleet of a size drawn uniformly in
  // [active_min, count] (training over varied fleet sizes); the other UAVs,
  // drawn at random, stay grounded: down from slot 0, as failed ones.
  int active_min = 0;
};

struct ActionConfig {
  double slow_speed_mps = 10.0;      // +-x, +-y slow
  double fast_speed_mps = 30.0;      // +-x, +-y fast
  double vertical_speed_mps = 5.0;   // +-z
};

struct EpisodeConfig {
  int slots = 200;          // T
  double slot_s = 1.0;      // dt
};

enum class FailureMode { kNone, kRandom, kScheduled };
// Each mode with its spelling in YAML, --set and config.yaml: none, random, scheduled.
const std::vector<std::pair<FailureMode, std::string>>& FailureModeNames();
// The same for the users' distribution: clustered, uniform.
const std::vector<std::pair<UserDistribution, std::string>>& UserDistributionNames();

struct FailureConfig {
  // none: no failure; random: with `probability` an episode has failures, at
  // a slot uniform in [earliest_slot, latest_slot] (`staggered`: each failure
  // at a slot of its own, drawn in that window); scheduled: at `slot`, UAV
  // `uav` (-1: drawn; the resilience test: uav -1, slot 100).  An episode
  // with failures loses `count` UAVs, or the `share` of the fleet when share
  // > 0 (rounded to the nearest, at least 1), each drawn among the alive
  // that have not failed yet.  With `recover_after_slots` > 0 a failed UAV
  // comes back that many slots later, where it stopped, at rest (a restarted
  // actor process); a UAV fails at most once an episode.  README, "Model
  // choices".
  FailureMode mode = FailureMode::kRandom;
  double probability = 0.5;
  int earliest_slot = 50;
  int latest_slot = 150;
  int uav = -1;
  int slot = 100;
  int count = 1;
  double share = 0.0;
  bool staggered = false;
  int recover_after_slots = 0;
};

// UAVs that fail in an episode with failures: `share` of the fleet when set, else `count`.
// (`num_uavs`: the episode's flying fleet.)
int FailureCount(const FailureConfig& f, int num_uavs);

struct SimConfig {
  std::string scenario = "urban";
  AreaConfig area;
  GbsConfig gbs;
  UavConfig uav;
  ActionConfig action;
  UserConfig users;
  ChannelConfig channel;
  PropulsionConfig propulsion;
  RewardConfig reward;
  EpisodeConfig episode;
  FailureConfig failure;
  PhaseConfig phase;
};

inline const std::vector<std::string>& ScenarioNames() {
  static const std::vector<std::string> kNames = {"urban", "suburban", "rural"};
  return kNames;
}

// The defaults of one scenario of the spec; error for an unknown name.
StatusOr<SimConfig> ScenarioPreset(const std::string& scenario);

// Binds a schema to `cfg` (keys like `channel.los_a`).
ConfigSchema SimConfigSchema(SimConfig& cfg);

// Loads `path` (empty: the `scenario` preset alone), then applies overrides
// `key=value`; validates ranges and cross-field constraints.
StatusOr<SimConfig> LoadSimConfig(const std::string& path,
                                  const std::vector<std::string>& overrides = {},
                                  const std::string& scenario = "");

// Cross-field checks (corridor ordering, failure slots within the episode...).
Status ValidateSimConfig(const SimConfig& cfg);

std::string SimConfigToYaml(const SimConfig& cfg);

// Each model's parameters, composed from the scenario's sections (the
// models read nothing else of it).
ChannelParams ChannelParamsOf(const SimConfig& cfg);
SlotEvaluatorParams SlotEvaluatorParamsOf(const SimConfig& cfg);
KinematicsParams KinematicsParamsOf(const SimConfig& cfg);

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_ENV_SIM_CONFIG_H_
