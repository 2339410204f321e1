#include "common/rollout/rollout_codec.h"

#include <cmath>

#include "messages.pb.h"

namespace tag::rollout {

void EncodeStep(const StepRecord& rec, bool final, msg::RolloutStep* out) {
  out->set_final(final);
  out->set_num_envs(rec.num_envs);
  out->set_num_agents(rec.num_agents);
  out->set_obs_dim(rec.obs_dim);
  out->set_state_dim(rec.state_dim);
  out->set_neighbour_dim(rec.neighbour_dim);
  *out->mutable_obs() = {rec.obs.begin(), rec.obs.end()};
  *out->mutable_global_state() = {rec.global_state.begin(), rec.global_state.end()};
  *out->mutable_neighbours() = {rec.neighbours.begin(), rec.neighbours.end()};
  *out->mutable_mask() = {rec.mask.begin(), rec.mask.end()};
  for (uint8_t a : rec.alive) out->add_alive(a != 0);
  bool any_late = false;
  for (size_t i = 0; i < rec.alive.size(); ++i) any_late |= rec.alive[i] && !rec.acted[i];
  if (any_late)
    for (size_t i = 0; i < rec.alive.size(); ++i) out->add_late(rec.alive[i] && !rec.acted[i]);
  if (!final) {
    *out->mutable_actions() = {rec.actions.begin(), rec.actions.end()};
    *out->mutable_log_probs() = {rec.log_probs.begin(), rec.log_probs.end()};
    *out->mutable_rewards() = {rec.rewards.begin(), rec.rewards.end()};
  }
}

void FillStep(const msg::RolloutStep& in, StepRecord* rec) {
  const int E = static_cast<int>(in.num_envs()), K = static_cast<int>(in.num_agents());
  const size_t n = static_cast<size_t>(E) * K;
  rec->num_envs = E;
  rec->num_agents = K;
  rec->obs_dim = static_cast<int>(in.obs_dim());
  rec->state_dim = static_cast<int>(in.state_dim());
  rec->neighbour_dim = static_cast<int>(in.neighbour_dim());
  rec->obs.assign(in.obs().begin(), in.obs().end());
  rec->global_state.assign(in.global_state().begin(), in.global_state().end());
  rec->neighbours.assign(in.neighbours().begin(), in.neighbours().end());
  rec->mask.assign(in.mask().begin(), in.mask().end());
  rec->alive.assign(in.alive().begin(), in.alive().end());
  rec->acted = rec->alive;
  for (int i = 0; i < in.late_size(); ++i)
    if (in.late(i)) rec->acted[i] = 0;
  if (in.final()) {
    rec->actions.assign(n, kHoverAction);
    rec->log_probs.assign(n, 0.0f);
    rec->rewards.assign(E, 0.0f);
  } else {
    rec->actions.assign(in.actions().begin(), in.actions().end());
    rec->log_probs.assign(in.log_probs().begin(), in.log_probs().end());
    rec->rewards.assign(in.rewards().begin(), in.rewards().end());
  }
}


void EncodeEpisode(const EpisodeRow& r, int64_t missed, msg::EpisodeMetrics* out) {
  out->set_episode(r.episode);
  out->set_phase(r.phase);
  out->set_reward(r.reward);
  out->set_coverage(r.coverage);
  out->set_jain(r.jain);
  out->set_handoffs(r.handoffs);
  out->set_energy_efficiency_bps_per_w(r.energy_efficiency_bps_per_w);
  out->set_sum_rate_bps(r.sum_rate_bps);
  out->set_min_rate_bps(r.min_rate_bps);
  out->set_alive_uavs_end(r.alive_uavs_end);
  out->set_slots(r.slots);
  out->set_separations(r.separations);
  out->set_missed_actions(missed);
  out->set_uav_distance_m(r.uav_distance_m);
}

EpisodeRow DecodeEpisode(const msg::EpisodeMetrics& in) {
  EpisodeRow r;
  r.episode = static_cast<int64_t>(in.episode());
  r.phase = in.phase();
  r.reward = in.reward();
  r.coverage = in.coverage();
  r.jain = in.jain();
  r.handoffs = in.handoffs();
  r.energy_efficiency_bps_per_w = in.energy_efficiency_bps_per_w();
  r.sum_rate_bps = in.sum_rate_bps();
  r.min_rate_bps = in.min_rate_bps();
  r.alive_uavs_end = in.alive_uavs_end();
  r.slots = in.slots();
  r.separations = in.separations();
  r.uav_distance_m = in.uav_distance_m();
  return r;
}

}  // namespace tag::rollout
