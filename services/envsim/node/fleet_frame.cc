#include "services/envsim/node/fleet_frame.h"

#include "messages.pb.h"

namespace tag::envsim {

void EncodeFleetFrame(const UavNetworkEnv& env, const StepResult& result,
                      const FleetFrameHeader& header, const std::vector<ActorHealthView>& actors,
                      msg::FleetFrame* out) {
  const SimConfig& cfg = env.config();
  out->Clear();
  out->set_envsim_id(header.envsim_id);
  out->set_iteration(header.iteration);
  out->set_episode(header.episode);
  out->set_slot(result.slot);
  out->set_episode_slots(cfg.episode.slots);
  out->set_phase(header.phase);
  out->set_scenario(cfg.scenario);
  out->set_area_size_m(cfg.area.size_m);
  out->set_half_beamwidth_deg(cfg.uav.half_beamwidth_deg);
  const std::vector<int>& load = env.detail().load;  // users per node, GBS first
  auto served = [&](size_t node) { return node < load.size() ? load[node] : 0; };
  msg::FleetFrame::Node* gbs = out->add_nodes();
  gbs->set_x_m(cfg.gbs.x_m);
  gbs->set_y_m(cfg.gbs.y_m);
  gbs->set_z_m(cfg.gbs.height_m);
  gbs->set_alive(true);
  gbs->set_serving_users(served(0));
  for (size_t k = 0; k < env.uavs().size(); ++k) {
    const UavState& u = env.uavs()[k];
    msg::FleetFrame::Node* n = out->add_nodes();
    n->set_x_m(u.pos_m.x());
    n->set_y_m(u.pos_m.y());
    n->set_z_m(u.pos_m.z());
    n->set_alive(u.alive);
    n->set_serving_users(served(k + 1));
  }
  const UserPositions& users = env.users();
  const std::vector<int>& serving = env.serving_nodes();
  for (int m = 0; m < users.size(); ++m) {
    out->add_user_x_m(static_cast<float>(users.x_m[m]));
    out->add_user_y_m(static_cast<float>(users.y_m[m]));
    out->add_user_node(m < static_cast<int>(serving.size()) ? serving[m] : -1);
  }
  const SlotMetrics& m = result.metrics;
  out->set_coverage(m.coverage);
  out->set_jain(m.jain);
  out->set_handoffs(m.handoffs);
  out->set_reward(m.reward);
  out->set_energy_efficiency_bps_per_w(m.energy_efficiency_bps_per_w);
  for (const ActorHealthView& a : actors) {
    msg::FleetFrame::ActorHealth* h = out->add_actors();
    h->set_present(a.present);
    h->set_policy_version(a.policy_version);
    h->set_missed_slots(a.missed_slots);
    h->set_round_trip_p50_us(a.round_trip_p50_us);
    h->set_round_trip_p99_us(a.round_trip_p99_us);
  }
}

}  // namespace tag::envsim
