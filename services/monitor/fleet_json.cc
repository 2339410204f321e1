#include "services/monitor/fleet_json.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "messages.pb.h"

namespace tag::monitor {

using json = nlohmann::json;

namespace {

// To `per_unit` steps per unit (10: 0.1 m), dividing by an exact power of ten
// so that the shortest printed form is the rounded one (0.8234, not 0.82340000000000002).
double Round(double x, double per_unit) { return std::round(x * per_unit) / per_unit; }

json Header(const msg::FleetFrame& f) {
  return {{"envsim", f.envsim_id()}, {"iteration", f.iteration()}, {"episode", f.episode()},
          {"slot", f.slot()},        {"episode_slots", f.episode_slots()}, {"phase", f.phase()},
          {"scenario", f.scenario()}};
}

std::string Schema(const std::string& title, const json& properties) {
  return json{{"$schema", "https://json-schema.org/draft/2020-12/schema"},
              {"title", title},
              {"type", "object"},
              {"properties", properties}}
      .dump();
}

const json kHeaderProps = {{"envsim", {{"type", "integer"}}},
                           {"iteration", {{"type", "integer"}}},
                           {"episode", {{"type", "integer"}}},
                           {"slot", {{"type", "integer"}}},
                           {"episode_slots", {{"type", "integer"}}},
                           {"phase", {{"type", "string"}}},
                           {"scenario", {{"type", "string"}}}};

json WithHeader(json props) {
  for (auto& [k, v] : kHeaderProps.items()) props[k] = v;
  return props;
}

}  // namespace

std::vector<ChannelInfo> MonitorChannels() {
  const json num = {{"type", "number"}}, integer = {{"type", "integer"}},
             boolean = {{"type", "boolean"}};
  const json node = {{"type", "object"},
                     {"properties",
                      {{"id", integer},
                       {"kind", {{"type", "string"}, {"enum", {"gbs", "uav"}}}},
                       {"uav", integer},
                       {"x_m", num},
                       {"y_m", num},
                       {"z_m", num},
                       {"alive", boolean},
                       {"serving_users", integer},
                       {"footprint_radius_m", num}}}};
  const json actor = {{"type", "object"},
                      {"properties",
                       {{"agent", integer},
                        {"present", boolean},
                        {"policy_version", integer},
                        {"missed_slots", integer},
                        {"round_trip_p50_us", num},
                        {"round_trip_p99_us", num}}}};
  return {
      {"/fleet", "tag.Fleet",
       Schema("the GBS and the UAVs",
              WithHeader({{"area_size_m", num},
                          {"alive_uavs", integer},
                          {"nodes", {{"type", "array"}, {"items", node}}}}))},
      {"/users", "tag.Users",
       Schema("every user's position and serving node (0: GBS, k + 1: UAV k)",
              WithHeader({{"x_m", {{"type", "array"}, {"items", num}}},
                          {"y_m", {{"type", "array"}, {"items", num}}},
                          {"node", {{"type", "array"}, {"items", integer}}}}))},
      {"/metrics", "tag.SlotMetrics",
       Schema("the slot's metrics (system-model.md)",
              WithHeader({{"coverage", num},
                          {"jain", num},
                          {"handoffs", integer},
                          {"reward", num},
                          {"energy_efficiency_bps_per_w", num},
                          {"alive_uavs", integer}}))},
      {"/health", "tag.ActorHealth",
       Schema("envsim's view of each actor",
              WithHeader({{"actors", {{"type", "array"}, {"items", actor}}}}))},
      {"/learner", "tag.LearnerProgress",
       Schema("the learner after an update",
              {{"method", {{"type", "string"}}},
               {"update", integer},
               {"policy_version", integer},
               {"episodes_done", integer},
               {"episodes_total", integer},
               {"mean_reward", num},
               {"mean_coverage", num},
               {"policy_loss", num},
               {"value_loss", num},
               {"entropy", num},
               {"epsilon", num},
               {"td_loss", num},
               {"rollout_s", num},
               {"update_s", num},
               {"seconds_per_episode", num}})},
  };
}

namespace {
int AliveUavs(const msg::FleetFrame& f) {
  int alive = 0;
  for (int i = 1; i < f.nodes_size(); ++i) alive += f.nodes(i).alive();
  return alive;
}
}  // namespace

std::string FleetJson(const msg::FleetFrame& f) {
  json j = Header(f);
  j["area_size_m"] = f.area_size_m();
  j["alive_uavs"] = AliveUavs(f);
  const double tan_beam = std::tan(f.half_beamwidth_deg() * M_PI / 180.0);
  json nodes = json::array();
  for (int i = 0; i < f.nodes_size(); ++i) {
    const msg::FleetFrame::Node& n = f.nodes(i);
    json o = {{"id", i},
              {"kind", i == 0 ? "gbs" : "uav"},
              {"x_m", Round(n.x_m(), 10)},
              {"y_m", Round(n.y_m(), 10)},
              {"z_m", Round(n.z_m(), 10)},
              {"alive", n.alive()},
              {"serving_users", n.serving_users()}};
    if (i > 0) {
      o["uav"] = i - 1;
      o["footprint_radius_m"] = Round(n.z_m() * tan_beam, 10);
    }
    nodes.push_back(std::move(o));
  }
  j["nodes"] = std::move(nodes);
  return j.dump();
}

std::string UsersJson(const msg::FleetFrame& f) {
  json j = Header(f);
  json x = json::array(), y = json::array(), node = json::array();
  for (int m = 0; m < f.user_x_m_size(); ++m) {
    x.push_back(Round(f.user_x_m(m), 10));
    y.push_back(Round(f.user_y_m(m), 10));
    node.push_back(m < f.user_node_size() ? f.user_node(m) : -1);
  }
  j["x_m"] = std::move(x);
  j["y_m"] = std::move(y);
  j["node"] = std::move(node);
  return j.dump();
}

std::string MetricsJson(const msg::FleetFrame& f) {
  json j = Header(f);
  j["coverage"] = Round(f.coverage(), 1e4);
  j["jain"] = Round(f.jain(), 1e4);
  j["handoffs"] = f.handoffs();
  j["reward"] = Round(f.reward(), 1e3);
  j["energy_efficiency_bps_per_w"] = std::round(f.energy_efficiency_bps_per_w());
  j["alive_uavs"] = AliveUavs(f);
  return j.dump();
}

std::string HealthJson(const msg::FleetFrame& f) {
  json j = Header(f);
  json actors = json::array();
  for (int k = 0; k < f.actors_size(); ++k) {
    const msg::FleetFrame::ActorHealth& a = f.actors(k);
    actors.push_back({{"agent", k},
                      {"present", a.present()},
                      {"policy_version", a.policy_version()},
                      {"missed_slots", a.missed_slots()},
                      {"round_trip_p50_us", std::round(a.round_trip_p50_us())},
                      {"round_trip_p99_us", std::round(a.round_trip_p99_us())}});
  }
  j["actors"] = std::move(actors);
  return j.dump();
}

std::string LearnerJson(const msg::LearnerProgress& p) {
  return json{{"method", p.method()},
              {"update", p.update()},
              {"policy_version", p.policy_version()},
              {"episodes_done", p.episodes_done()},
              {"episodes_total", p.episodes_total()},
              {"mean_reward", Round(p.mean_reward(), 1e3)},
              {"mean_coverage", Round(p.mean_coverage(), 1e4)},
              {"policy_loss", Round(p.policy_loss(), 1e5)},
              {"value_loss", Round(p.value_loss(), 1e5)},
              {"entropy", Round(p.entropy(), 1e4)},
              {"epsilon", Round(p.epsilon(), 1e4)},
              {"td_loss", Round(p.td_loss(), 1e5)},
              {"rollout_s", Round(p.rollout_s(), 1e3)},
              {"update_s", Round(p.update_s(), 1e3)},
              {"seconds_per_episode", Round(p.seconds_per_episode(), 1e4)}}
      .dump();
}

}  // namespace tag::monitor
