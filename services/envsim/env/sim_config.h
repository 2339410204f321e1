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
#include <vector>

#include "common/config_schema.h"
#include "common/phases.h"
#include "common/status.h"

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

struct UserConfig {
  int count = 140;                    // M
  std::string distribution = "clustered";  // clustered (RPGM) or uniform (Gauss-Markov)
  double cluster_margin_m = 100.0;    // cluster centres uniform in [margin, size - margin]^2
  double cluster_sigma_m = 50.0;      // sigma_c
  double group_speed_mps = 10.0;      // RPGM centre speed (standard phase)
  double heading_noise_deg = 15.0;    // RPGM heading perturbation std per slot
  double offset_walk_std_m = 1.0;     // per-slot random walk of a user's offset
  double offset_limit_sigmas = 3.0;   // offsets kept within this many sigma_c
  double gm_memory = 0.8;             // Gauss-Markov alpha
  double gm_mean_speed_mps = 5.0;     // |v_bar|
  double gm_noise_std_mps = 2.0;      // eps std per axis
  double max_speed_mps = 15.0;        // user speed cap
  double merging_speed_mps = 10.0;    // phase `merging`: toward the map centre
  double evacuation_speed_mps = 15.0; // phase `evacuation`: away from the map centre
};

struct ChannelConfig {
  double carrier_hz = 2.0e9;
  double light_speed_mps = 3.0e8;
  double bandwidth_hz = 20.0e6;
  double noise_psd_dbm_per_hz = -174.0;
  double noise_figure_db = 7.0;
  double gbs_ref_distance_m = 1.0;      // d0
  double gbs_pathloss_exponent = 3.5;   // kappa
  double gbs_shadowing_std_db = 8.0;    // sigma of chi, drawn once per user per episode
  double los_a = 12.08;                 // Al-Hourani a
  double los_b = 0.11;                  // Al-Hourani b
  double eta_los_db = 1.6;
  double eta_nlos_db = 23.0;
};

struct PropulsionConfig {  // Zeng et al. 2019, rotary wing
  double blade_profile_power_w = 79.8563;  // P0
  double induced_power_w = 88.6279;        // P_i
  double tip_speed_mps = 120.0;            // U_tip
  double induced_velocity_mps = 4.03;      // v0
  double fuselage_drag_ratio = 0.6;        // d0
  double air_density_kg_m3 = 1.225;        // rho
  double rotor_solidity = 0.05;            // s
  double rotor_disc_area_m2 = 0.503;       // A
};

struct RewardConfig {
  double coverage_weight = 3.5;
  double energy_efficiency_weight = 0.1;
  double jain_weight = 0.5;
  double min_rate_weight = 0.5;
  double handoff_weight = 0.1;             // times the raw handoff count C_ho (spec, revised)
  bool handoff_per_user = false;           // the first spec's C_ho / M, kept for ablations
  double rate_threshold_bps = 1.0e6;       // R_th for coverage and Rmin_n
  double ee_norm_bps_per_w = 2.0e6;        // EE_n = min(E_ee / this, 1)
};

struct EpisodeConfig {
  int slots = 200;          // T
  double slot_s = 1.0;      // dt
};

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
  std::string mode = "random";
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

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_ENV_SIM_CONFIG_H_
