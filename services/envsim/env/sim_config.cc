#include "services/envsim/env/sim_config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>

namespace tag::envsim {

StatusOr<SimConfig> ScenarioPreset(const std::string& scenario) {
  SimConfig cfg;  // the urban defaults
  cfg.scenario = scenario;
  if (scenario == "urban") {
    return cfg;
  }
  if (scenario == "suburban") {
    cfg.users.cluster_sigma_m = 100.0;
    cfg.channel.los_a = 9.61;
    cfg.channel.los_b = 0.16;
    cfg.channel.eta_los_db = 1.0;
    cfg.channel.eta_nlos_db = 20.0;
    return cfg;
  }
  if (scenario == "rural") {
    cfg.users.distribution = UserDistribution::kUniform;
    cfg.channel.los_a = 4.88;
    cfg.channel.los_b = 0.43;
    cfg.channel.eta_los_db = 0.1;
    cfg.channel.eta_nlos_db = 21.0;
    return cfg;
  }
  return Status::Error("unknown scenario '" + scenario + "' (expected urban, suburban or rural)");
}

namespace {

// The scenario and the area.
void AddScenarioKeys(SimConfig& c, ConfigSchema& s) {
  s.AddEnum("scenario", &c.scenario, ScenarioNames(), "preset the other keys override");
  s.AddDouble("area.size_m", &c.area.size_m, 100, 1e5, "side of the square area D [0, size]^2");
}

// The ground base station.
void AddGbsKeys(SimConfig& c, ConfigSchema& s) {
  s.AddDouble("gbs.x_m", &c.gbs.x_m, 0, 1e5, "GBS x");
  s.AddDouble("gbs.y_m", &c.gbs.y_m, 0, 1e5, "GBS y");
  s.AddDouble("gbs.height_m", &c.gbs.height_m, 0, 500, "GBS antenna height");
  s.AddDouble("gbs.tx_power_dbm", &c.gbs.tx_power_dbm, -30, 80, "GBS transmit power");
  s.AddDouble("gbs.antenna_gain_dbi", &c.gbs.antenna_gain_dbi, -30, 40, "GBS antenna gain");
  s.AddDouble("gbs.power_w", &c.gbs.power_w, 0, 1e5, "GBS constant power P_GBS");
}

// The UAVs: fleet, corridor, radio, kinematics.
void AddUavKeys(SimConfig& c, ConfigSchema& s) {
  s.AddInt("uav.count", &c.uav.count, 1, 1024, "number of UAVs K_U");
  s.AddInt("uav.active_min", &c.uav.active_min, 0, 1024,
           "> 0: an episode flies a fleet of a size drawn in [active_min, count]; 0: all");
  s.AddDouble("uav.min_altitude_m", &c.uav.min_altitude_m, 1, 10000, "corridor floor H_min");
  s.AddDouble("uav.max_altitude_m", &c.uav.max_altitude_m, 1, 10000, "corridor ceiling H_max");
  s.AddDouble("uav.start_radius_m", &c.uav.start_radius_m, 0, 1e5,
              "take-off: uniform within this horizontal radius of the GBS");
  s.AddDouble("uav.start_altitude_m", &c.uav.start_altitude_m, 1, 10000, "take-off altitude");
  s.AddDouble("uav.tx_power_dbm", &c.uav.tx_power_dbm, -30, 80, "UAV transmit power");
  s.AddDouble("uav.main_lobe_gain_dbi", &c.uav.main_lobe_gain_dbi, -40, 40, "G_main");
  s.AddDouble("uav.side_lobe_gain_dbi", &c.uav.side_lobe_gain_dbi, -40, 40, "G_side");
  s.AddDouble("uav.half_beamwidth_deg", &c.uav.half_beamwidth_deg, 0, 90,
              "Theta_B: main lobe if off-axis angle <= this");
  s.AddDouble("uav.comm_power_w", &c.uav.comm_power_w, 0, 1e4, "P_comm per alive UAV");
  s.AddDouble("uav.max_speed_mps", &c.uav.max_speed_mps, 0.1, 200, "V_max");
  s.AddDouble("uav.inertia", &c.uav.inertia, 0, 0.999, "beta of the velocity update");
  s.AddDouble("uav.velocity_noise_std_mps", &c.uav.velocity_noise_std_mps, 0, 50,
              "mechanical noise std per axis");
  s.AddDouble("uav.safety_distance_m", &c.uav.safety_distance_m, 0, 1000, "d_safe");
  s.AddDouble("uav.comm_range_m", &c.uav.comm_range_m, 0, 1e6, "R_comm between UAVs");
}

// The actions' target speeds.
void AddActionKeys(SimConfig& c, ConfigSchema& s) {
  s.AddDouble("action.slow_speed_mps", &c.action.slow_speed_mps, 0, 200, "+-x/+-y slow target");
  s.AddDouble("action.fast_speed_mps", &c.action.fast_speed_mps, 0, 200, "+-x/+-y fast target");
  s.AddDouble("action.vertical_speed_mps", &c.action.vertical_speed_mps, 0, 100, "+-z target");
}

// The users and their mobility.
void AddUserKeys(SimConfig& c, ConfigSchema& s) {
  s.AddInt("users.count", &c.users.count, 1, 1000000, "number of users M");
  s.AddEnum("users.distribution", &c.users.distribution, UserDistributionNames(),
            "clustered: RPGM groups; uniform: Gauss-Markov");
  s.AddDouble("users.cluster_margin_m", &c.users.cluster_margin_m, 0, 1e5,
              "cluster centres uniform in [margin, size - margin]^2");
  s.AddDouble("users.cluster_sigma_m", &c.users.cluster_sigma_m, 0, 1e5, "sigma_c");
  s.AddDouble("users.group_speed_mps", &c.users.group_speed_mps, 0, 100, "RPGM centre speed");
  s.AddDouble("users.heading_noise_deg", &c.users.heading_noise_deg, 0, 180,
              "RPGM heading noise std per slot");
  s.AddDouble("users.offset_walk_std_m", &c.users.offset_walk_std_m, 0, 100,
              "per-slot random walk of a user's offset");
  s.AddDouble("users.offset_limit_sigmas", &c.users.offset_limit_sigmas, 0, 100,
              "offsets kept within this many sigma_c");
  s.AddDouble("users.gm_memory", &c.users.gm_memory, 0, 1, "Gauss-Markov alpha");
  s.AddDouble("users.gm_mean_speed_mps", &c.users.gm_mean_speed_mps, 0, 100, "|v_bar|");
  s.AddDouble("users.gm_noise_std_mps", &c.users.gm_noise_std_mps, 0, 100, "eps std per axis");
  s.AddDouble("users.max_speed_mps", &c.users.max_speed_mps, 0, 200, "user speed cap");
  s.AddDouble("users.merging_speed_mps", &c.users.merging_speed_mps, 0, 200,
              "merging phase: toward the map centre");
  s.AddDouble("users.evacuation_speed_mps", &c.users.evacuation_speed_mps, 0, 200,
              "evacuation phase: away from the map centre");
}

// The channels.
void AddChannelKeys(SimConfig& c, ConfigSchema& s) {
  s.AddDouble("channel.carrier_hz", &c.channel.carrier_hz, 1e6, 1e12, "f_c");
  s.AddDouble("channel.light_speed_mps", &c.channel.light_speed_mps, 1e8, 1e9, "c");
  s.AddDouble("channel.bandwidth_hz", &c.channel.bandwidth_hz, 1e3, 1e11, "B");
  s.AddDouble("channel.noise_psd_dbm_per_hz", &c.channel.noise_psd_dbm_per_hz, -250, 0, "N_0");
  s.AddDouble("channel.noise_figure_db", &c.channel.noise_figure_db, 0, 50, "receiver NF");
  s.AddDouble("channel.gbs_ref_distance_m", &c.channel.gbs_ref_distance_m, 0.01, 1000, "d0");
  s.AddDouble("channel.gbs_pathloss_exponent", &c.channel.gbs_pathloss_exponent, 1, 10, "kappa");
  s.AddDouble("channel.gbs_shadowing_std_db", &c.channel.gbs_shadowing_std_db, 0, 30,
              "sigma of the GBS shadowing, drawn per user per episode");
  s.AddDouble("channel.los_a", &c.channel.los_a, 0.01, 100, "Al-Hourani a");
  s.AddDouble("channel.los_b", &c.channel.los_b, 0.001, 10, "Al-Hourani b");
  s.AddDouble("channel.eta_los_db", &c.channel.eta_los_db, 0, 100, "LoS excess loss");
  s.AddDouble("channel.eta_nlos_db", &c.channel.eta_nlos_db, 0, 100, "NLoS excess loss");
}

// Rotary-wing propulsion power.
void AddPropulsionKeys(SimConfig& c, ConfigSchema& s) {
  auto& p = c.propulsion;
  s.AddDouble("propulsion.blade_profile_power_w", &p.blade_profile_power_w, 0, 1e5, "P0");
  s.AddDouble("propulsion.induced_power_w", &p.induced_power_w, 0, 1e5, "P_i");
  s.AddDouble("propulsion.tip_speed_mps", &p.tip_speed_mps, 1, 1000, "U_tip");
  s.AddDouble("propulsion.induced_velocity_mps", &p.induced_velocity_mps, 0.01, 100, "v0");
  s.AddDouble("propulsion.fuselage_drag_ratio", &p.fuselage_drag_ratio, 0, 10, "d0");
  s.AddDouble("propulsion.air_density_kg_m3", &p.air_density_kg_m3, 0, 10, "rho");
  s.AddDouble("propulsion.rotor_solidity", &p.rotor_solidity, 0, 1, "s");
  s.AddDouble("propulsion.rotor_disc_area_m2", &p.rotor_disc_area_m2, 0, 100, "A");
}

// The reward's weights and norms.
void AddRewardKeys(SimConfig& c, ConfigSchema& s) {
  auto& r = c.reward;
  s.AddDouble("reward.coverage_weight", &r.coverage_weight, -100, 100, "lambda_cov");
  s.AddDouble("reward.energy_efficiency_weight", &r.energy_efficiency_weight, -100, 100,
              "lambda_ee");
  s.AddDouble("reward.jain_weight", &r.jain_weight, -100, 100, "lambda_jr");
  s.AddDouble("reward.min_rate_weight", &r.min_rate_weight, -100, 100, "lambda_min");
  s.AddDouble("reward.handoff_weight", &r.handoff_weight, -100, 100,
              "lambda_ho, times the handoff count C_ho");
  s.AddBool("reward.handoff_per_user", &r.handoff_per_user,
            "divide C_ho by M (the first spec's form, for ablations)");
  s.AddDouble("reward.rate_threshold_bps", &r.rate_threshold_bps, 1, 1e12, "R_th");
  s.AddDouble("reward.ee_norm_bps_per_w", &r.ee_norm_bps_per_w, 1, 1e12,
              "EE_n = min(E_ee / this, 1)");
}

// The episode's slots.
void AddEpisodeKeys(SimConfig& c, ConfigSchema& s) {
  s.AddInt("episode.slots", &c.episode.slots, 1, 1000000, "slots per episode T");
  s.AddDouble("episode.slot_s", &c.episode.slot_s, 1e-3, 3600, "slot length dt");
}

// Node failures.
void AddFailureKeys(SimConfig& c, ConfigSchema& s) {
  s.AddEnum("failure.mode", &c.failure.mode, FailureModeNames(),
            "how UAVs fail during an episode");
  s.AddDouble("failure.probability", &c.failure.probability, 0, 1,
              "random: chance that one UAV fails in an episode");
  s.AddInt("failure.earliest_slot", &c.failure.earliest_slot, 0, 1000000,
           "random: first slot a failure may happen");
  s.AddInt("failure.latest_slot", &c.failure.latest_slot, 0, 1000000,
           "random: last slot a failure may happen");
  s.AddInt("failure.uav", &c.failure.uav, -1, 1023, "scheduled: UAV index 0.., -1 = random");
  s.AddInt("failure.slot", &c.failure.slot, 0, 1000000, "scheduled: slot of the failure");
  s.AddInt("failure.count", &c.failure.count, 1, 1024,
           "UAVs that fail in an episode with failures");
  s.AddDouble("failure.share", &c.failure.share, 0, 1,
              "or this share of the fleet (rounded, at least 1); 0: use failure.count");
  s.AddBool("failure.staggered", &c.failure.staggered,
            "random: each failure at its own slot in the window (else all at one)");
  s.AddInt("failure.recover_after_slots", &c.failure.recover_after_slots, 0, 1000000,
           "a failed UAV comes back this many slots later (0: never)");
}

// The mobility phases' schedule.
void AddPhaseKeys(SimConfig& c, ConfigSchema& s) {
  s.AddInt("phase.merging_from_episode", &c.phase.merging_from_episode, 0, 100000000,
           "first episode of the merging phase");
  s.AddInt("phase.evacuation_from_episode", &c.phase.evacuation_from_episode, 0, 100000000,
           "first episode of the evacuation phase");
}

}  // namespace

// Every key, section by section, in the order config.yaml lists them.
ConfigSchema SimConfigSchema(SimConfig& c) {
  ConfigSchema s;
  AddScenarioKeys(c, s);
  AddGbsKeys(c, s);
  AddUavKeys(c, s);
  AddActionKeys(c, s);
  AddUserKeys(c, s);
  AddChannelKeys(c, s);
  AddPropulsionKeys(c, s);
  AddRewardKeys(c, s);
  AddEpisodeKeys(c, s);
  AddFailureKeys(c, s);
  AddPhaseKeys(c, s);
  return s;
}

const std::vector<std::pair<FailureMode, std::string>>& FailureModeNames() {
  static const std::vector<std::pair<FailureMode, std::string>> names{
      {FailureMode::kNone, "none"}, {FailureMode::kRandom, "random"},
      {FailureMode::kScheduled, "scheduled"}};
  return names;
}

const std::vector<std::pair<UserDistribution, std::string>>& UserDistributionNames() {
  static const std::vector<std::pair<UserDistribution, std::string>> names{
      {UserDistribution::kClustered, "clustered"}, {UserDistribution::kUniform, "uniform"}};
  return names;
}

int FailureCount(const FailureConfig& f, int num_uavs) {
  if (f.share <= 0) return f.count;
  return std::max(1, static_cast<int>(std::lround(f.share * num_uavs)));
}

Status ValidateSimConfig(const SimConfig& cfg) {
  SimConfig copy = cfg;
  Status s = SimConfigSchema(copy).Validate();
  if (!s.ok()) return s;
  auto err = [](const std::string& m) { return Status::Error("config: " + m); };
  if (cfg.uav.min_altitude_m > cfg.uav.max_altitude_m)
    return err("uav.min_altitude_m must not exceed uav.max_altitude_m");
  if (cfg.uav.start_altitude_m < cfg.uav.min_altitude_m ||
      cfg.uav.start_altitude_m > cfg.uav.max_altitude_m)
    return err("uav.start_altitude_m must lie in the altitude corridor");
  if (cfg.gbs.x_m > cfg.area.size_m || cfg.gbs.y_m > cfg.area.size_m)
    return err("gbs.x_m / gbs.y_m must lie inside the area");
  if (2 * cfg.users.cluster_margin_m > cfg.area.size_m)
    return err("users.cluster_margin_m must be at most half of area.size_m");
  if (cfg.failure.earliest_slot > cfg.failure.latest_slot)
    return err("failure.earliest_slot must not exceed failure.latest_slot");
  if (cfg.failure.uav >= cfg.uav.count)
    return err("failure.uav must be -1 or below uav.count");
  if (cfg.uav.active_min > cfg.uav.count)
    return err("uav.active_min (" + std::to_string(cfg.uav.active_min) + ") exceeds uav.count (" +
               std::to_string(cfg.uav.count) + ")");
  if (cfg.failure.share > 0 && cfg.failure.count != 1)
    return err("give failure.count or failure.share, not both");
  if (cfg.failure.count > cfg.uav.count)
    return err("failure.count (" + std::to_string(cfg.failure.count) + ") exceeds uav.count (" +
               std::to_string(cfg.uav.count) + ")");
  if (cfg.failure.uav >= 0 && FailureCount(cfg.failure, cfg.uav.count) > 1)
    return err("failure.uav names one UAV: with more than one failure they are drawn (failure.uav -1)");
  if (cfg.failure.staggered && cfg.failure.mode != FailureMode::kRandom)
    return err("failure.staggered needs failure.mode random (a window to draw the slots in)");
  if (cfg.phase.merging_from_episode > cfg.phase.evacuation_from_episode)
    return err("phase.merging_from_episode must not exceed phase.evacuation_from_episode");
  return Status::Ok();
}

StatusOr<SimConfig> LoadSimConfig(const std::string& path, const std::vector<std::string>& overrides,
                                  const std::string& scenario) {
  // The scenario (argument, else the file's `scenario:` key, else urban)
  // picks the preset first, so the file's other keys override it.
  std::string name = scenario;
  YAML::Node root;
  if (!path.empty()) {
    StatusOr<YAML::Node> file = LoadYamlFile(path);
    if (!file.ok()) return file.status();
    root = *file;
    if (name.empty() && root.IsMap() && root["scenario"] && root["scenario"].IsScalar())
      name = root["scenario"].Scalar();
  }
  // A `scenario=` override selects the preset too (the last one wins).
  for (const auto& o : overrides)
    if (o.rfind("scenario=", 0) == 0) name = o.substr(9);
  if (name.empty()) name = "urban";
  StatusOr<SimConfig> preset = ScenarioPreset(name);
  if (!preset.ok()) return preset.status();
  SimConfig cfg = *preset;
  ConfigSchema schema = SimConfigSchema(cfg);
  if (!path.empty()) {
    Status s = schema.ApplyYaml(root);
    if (!s.ok()) return Status::Error(path + ": " + s.message());
    if (!scenario.empty()) cfg.scenario = scenario;  // the argument wins over the file
  }
  for (const auto& o : overrides) {
    Status s = schema.Override(o);
    if (!s.ok()) return s;
  }
  Status s = ValidateSimConfig(cfg);
  if (!s.ok()) return s;
  return cfg;
}

std::string SimConfigToYaml(const SimConfig& cfg) {
  SimConfig copy = cfg;
  return SimConfigSchema(copy).ToYaml();
}

ChannelParams ChannelParamsOf(const SimConfig& cfg) {
  ChannelParams p;
  p.channel = cfg.channel;
  p.gbs_tx_power_dbm = cfg.gbs.tx_power_dbm;
  p.gbs_antenna_gain_dbi = cfg.gbs.antenna_gain_dbi;
  p.uav_tx_power_dbm = cfg.uav.tx_power_dbm;
  p.uav_main_lobe_gain_dbi = cfg.uav.main_lobe_gain_dbi;
  p.uav_side_lobe_gain_dbi = cfg.uav.side_lobe_gain_dbi;
  p.uav_half_beamwidth_deg = cfg.uav.half_beamwidth_deg;
  return p;
}

SlotEvaluatorParams SlotEvaluatorParamsOf(const SimConfig& cfg) {
  SlotEvaluatorParams p;
  p.channel = ChannelParamsOf(cfg);
  p.uav_comm_power_w = cfg.uav.comm_power_w;
  p.gbs_power_w = cfg.gbs.power_w;
  p.reward = cfg.reward;
  p.propulsion = cfg.propulsion;
  return p;
}

KinematicsParams KinematicsParamsOf(const SimConfig& cfg) {
  KinematicsParams p;
  p.inertia = cfg.uav.inertia;
  p.velocity_noise_std_mps = cfg.uav.velocity_noise_std_mps;
  p.max_speed_mps = cfg.uav.max_speed_mps;
  p.slot_s = cfg.episode.slot_s;
  p.area_size_m = cfg.area.size_m;
  p.min_altitude_m = cfg.uav.min_altitude_m;
  p.max_altitude_m = cfg.uav.max_altitude_m;
  p.safety_distance_m = cfg.uav.safety_distance_m;
  p.slow_speed_mps = cfg.action.slow_speed_mps;
  p.fast_speed_mps = cfg.action.fast_speed_mps;
  p.vertical_speed_mps = cfg.action.vertical_speed_mps;
  return p;
}

}  // namespace tag::envsim
