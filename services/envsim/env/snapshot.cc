#include "services/envsim/env/snapshot.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "services/envsim/model/channel_model.h"
#include "services/envsim/model/slot_evaluator.h"

namespace tag::envsim {

namespace {

using json = nlohmann::json;

std::string Num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

Status ReadNumbers(const json& j, const std::string& field, size_t n, double* out) {
  if (!j.is_array()) return Status::Error(field + ": must be an array of " + std::to_string(n) +
                                          " numbers");
  if (j.size() != n)
    return Status::Error(field + ": has " + std::to_string(j.size()) + " entries, expected " +
                         std::to_string(n));
  for (size_t i = 0; i < n; ++i) {
    const std::string f = field + "[" + std::to_string(i) + "]";
    if (!j[i].is_number()) return Status::Error(f + ": must be a number");
    out[i] = j[i].get<double>();
    if (!std::isfinite(out[i])) return Status::Error(f + ": must be finite");
  }
  return Status::Ok();
}

Status InRange(const std::string& field, double v, double lo, double hi, const char* what) {
  if (v < lo || v > hi)
    return Status::Error(field + ": " + Num(v) + " is outside the " + what + " [" + Num(lo) +
                         ", " + Num(hi) + "]");
  return Status::Ok();
}

}  // namespace

StatusOr<Snapshot> ParseSnapshot(const json& j, const SimConfig& cfg) {
  if (!j.is_object()) return Status::Error("snapshot: must be a JSON object");
  Snapshot s;
  static const char* kKnown[] = {"scenario", "uavs", "users", "prev_serving"};
  for (const auto& [key, value] : j.items()) {
    bool known = false;
    for (const char* k : kKnown) known |= (key == k);
    if (!known) s.ignored_keys.push_back(key);
  }

  if (!j.contains("scenario")) return Status::Error("scenario: missing key");
  if (!j["scenario"].is_string()) return Status::Error("scenario: must be a string");
  s.scenario = j["scenario"].get<std::string>();
  if (!ScenarioPreset(s.scenario).ok())
    return Status::Error("scenario: '" + s.scenario + "' is not urban, suburban or rural");

  const double size = cfg.area.size_m;
  if (!j.contains("uavs")) return Status::Error("uavs: missing key");
  if (!j["uavs"].is_array()) return Status::Error("uavs: must be an array");
  for (size_t k = 0; k < j["uavs"].size(); ++k) {
    const json& u = j["uavs"][k];
    const std::string f = "uavs[" + std::to_string(k) + "]";
    if (!u.is_object()) return Status::Error(f + ": must be an object");
    Snapshot::Uav uav{};
    for (const char* key : {"pos", "vel", "alive"})
      if (!u.contains(key)) return Status::Error(f + "." + key + ": missing key");
    Status st = ReadNumbers(u["pos"], f + ".pos", 3, uav.pos_m);
    if (!st.ok()) return st;
    st = ReadNumbers(u["vel"], f + ".vel", 3, uav.vel_mps);
    if (!st.ok()) return st;
    if (!u["alive"].is_boolean()) return Status::Error(f + ".alive: must be true or false");
    uav.alive = u["alive"].get<bool>();
    for (int i = 0; i < 2; ++i) {
      st = InRange(f + ".pos[" + std::to_string(i) + "]", uav.pos_m[i], 0.0, size, "area");
      if (!st.ok()) return st;
    }
    st = InRange(f + ".pos[2]", uav.pos_m[2], cfg.uav.min_altitude_m, cfg.uav.max_altitude_m,
                 "altitude corridor");
    if (!st.ok()) return st;
    s.uavs.push_back(uav);
  }

  if (!j.contains("users")) return Status::Error("users: missing key");
  if (!j["users"].is_array()) return Status::Error("users: must be an array");
  if (j["users"].empty()) return Status::Error("users: must hold at least one user");
  for (size_t m = 0; m < j["users"].size(); ++m) {
    const std::string f = "users[" + std::to_string(m) + "]";
    std::array<double, 2> p{};
    Status st = ReadNumbers(j["users"][m], f, 2, p.data());
    if (!st.ok()) return st;
    for (int i = 0; i < 2; ++i) {
      st = InRange(f + "[" + std::to_string(i) + "]", p[i], 0.0, size, "area");
      if (!st.ok()) return st;
    }
    s.users_m.push_back(p);
  }

  if (j.contains("prev_serving") && !j["prev_serving"].is_null()) {
    const json& p = j["prev_serving"];
    if (!p.is_array()) return Status::Error("prev_serving: must be an array");
    if (p.size() != s.users_m.size())
      return Status::Error("prev_serving: has " + std::to_string(p.size()) +
                           " entries, expected one per user (" +
                           std::to_string(s.users_m.size()) + ")");
    for (size_t m = 0; m < p.size(); ++m) {
      const std::string f = "prev_serving[" + std::to_string(m) + "]";
      if (!p[m].is_number_integer()) return Status::Error(f + ": must be an integer");
      const long v = p[m].get<long>();
      if (v < 0 || v > static_cast<long>(s.uavs.size()))
        return Status::Error(f + ": node index " + std::to_string(v) + " is outside [0, " +
                             std::to_string(s.uavs.size()) + "]");
      s.prev_serving.push_back(static_cast<int>(v));
    }
  }
  return s;
}

json EvaluateSnapshot(const Snapshot& snap, const SimConfig& cfg) {
  const int k_uavs = static_cast<int>(snap.uavs.size());
  const int m_count = static_cast<int>(snap.users_m.size());
  NodePositions nodes;
  nodes.x_m.resize(k_uavs + 1);
  nodes.y_m.resize(k_uavs + 1);
  nodes.z_m.resize(k_uavs + 1);
  nodes.x_m[0] = cfg.gbs.x_m;
  nodes.y_m[0] = cfg.gbs.y_m;
  nodes.z_m[0] = cfg.gbs.height_m;
  std::vector<bool> active(k_uavs + 1, true);
  std::vector<double> speeds(k_uavs);
  for (int k = 0; k < k_uavs; ++k) {
    const Snapshot::Uav& u = snap.uavs[k];
    nodes.x_m[k + 1] = u.pos_m[0];
    nodes.y_m[k + 1] = u.pos_m[1];
    nodes.z_m[k + 1] = u.pos_m[2];
    active[k + 1] = u.alive;
    speeds[k] = std::sqrt(u.vel_mps[0] * u.vel_mps[0] + u.vel_mps[1] * u.vel_mps[1] +
                          u.vel_mps[2] * u.vel_mps[2]);
  }
  UserPositions users;
  users.x_m.resize(m_count);
  users.y_m.resize(m_count);
  for (int m = 0; m < m_count; ++m) {
    users.x_m[m] = snap.users_m[m][0];
    users.y_m[m] = snap.users_m[m][1];
  }

  ChannelModel channel(ChannelParamsOf(cfg));
  SlotEvaluator evaluator(SlotEvaluatorParamsOf(cfg));
  Eigen::ArrayXXd rx;
  channel.ReceivedPowerMw(nodes, users, Eigen::ArrayXd::Ones(m_count), rx);  // no shadowing
  SlotDetail d;
  const SlotMetrics met = evaluator.Evaluate(rx, active, speeds, snap.prev_serving, d);

  json out;
  out["serving"] = d.serving;
  std::vector<double> sinr_db(m_count), rate(m_count);
  for (int m = 0; m < m_count; ++m) {
    sinr_db[m] = 10.0 * std::log10(d.sinr[m]);
    rate[m] = d.rate_bps[m];
  }
  out["sinr_db"] = sinr_db;
  out["rate_bps"] = rate;
  out["load"] = d.load;
  out["sum_rate_bps"] = met.sum_rate_bps;
  out["coverage"] = met.coverage;
  out["jain"] = met.jain;
  out["min_rate_bps"] = met.min_rate_bps;
  out["handoffs"] = met.handoffs;
  out["uav_fly_power_w"] = d.uav_fly_power_w;
  out["total_power_w"] = met.total_power_w;
  out["energy_efficiency_bps_per_w"] = met.energy_efficiency_bps_per_w;
  out["reward"] = met.reward;
  return out;
}

StatusOr<json> EvaluateSnapshotFile(const std::string& snapshot_path,
                                    const std::string& config_path) {
  std::ifstream in(snapshot_path);
  if (!in) return Status::Error("cannot read snapshot file '" + snapshot_path + "'");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    return Status::Error("snapshot file '" + snapshot_path + "' is not valid JSON: " + e.what());
  }
  // The scenario picks the preset before the geometry checks use it; an
  // unknown or missing one falls back to urban so ParseSnapshot can name it.
  std::string scenario = "urban";
  if (j.is_object() && j.contains("scenario") && j["scenario"].is_string() &&
      ScenarioPreset(j["scenario"].get<std::string>()).ok())
    scenario = j["scenario"].get<std::string>();
  StatusOr<SimConfig> cfg =
      config_path.empty() ? ScenarioPreset(scenario) : LoadSimConfig(config_path, {}, scenario);
  if (!cfg.ok()) return cfg.status();
  StatusOr<Snapshot> snap = ParseSnapshot(j, *cfg);
  if (!snap.ok()) return snap.status();
  return EvaluateSnapshot(*snap, *cfg);
}

}  // namespace tag::envsim
