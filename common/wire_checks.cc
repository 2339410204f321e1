#include "common/wire_checks.h"

#include <cmath>
#include <string>

#include "common/agent_interface.h"

namespace tag::wire {

Status CheckObservations(const msg::Observations& o, uint32_t key, int agent, int obs_dim) {
  const uint64_t envs = o.num_envs();
  if (key != static_cast<uint32_t>(agent) || o.agent() != static_cast<uint32_t>(agent))
    return Status::Error("observation of wrong agent or sizes");
  if (envs == 0 || envs > 4096 || o.obs_dim() != static_cast<uint32_t>(obs_dim) ||
      static_cast<uint64_t>(o.obs_size()) != envs * o.obs_dim() ||
      static_cast<uint64_t>(o.alive_size()) != envs)
    return Status::Error("observation of wrong agent or sizes");
  for (float v : o.obs())
    if (!std::isfinite(v)) return Status::Error("non-finite observation");
  return Status::Ok();
}

Status CheckActions(const msg::Actions& a, uint32_t key, int num_envs, int num_agents,
                    int num_actions) {
  if (a.agent() >= static_cast<uint32_t>(num_agents) || key != a.agent() ||
      a.actions_size() != num_envs || a.log_probs_size() != num_envs)
    return Status::Error("actions of wrong agent or sizes");
  for (int e = 0; e < num_envs; ++e)
    if (a.actions(e) < 0 || a.actions(e) >= num_actions || !std::isfinite(a.log_probs(e)))
      return Status::Error("action out of range or non-finite log-probability");
  return Status::Ok();
}

Status CheckRolloutStep(const msg::RolloutStep& in, int E, int K, int obs_dim, int state_dim,
                        int nd) {
  auto expect = [](const char* field, int got, size_t want) -> Status {
    if (got != static_cast<int>(want))
      return Status::Error(std::string("rollout step: ") + field + " has " +
                           std::to_string(got) + " entries, expected " + std::to_string(want));
    return Status::Ok();
  };
  if (static_cast<int>(in.num_envs()) != E || static_cast<int>(in.num_agents()) != K ||
      static_cast<int>(in.obs_dim()) != obs_dim || static_cast<int>(in.state_dim()) != state_dim ||
      static_cast<int>(in.neighbour_dim()) != nd)
    return Status::Error("rollout step: shape does not match this run");
  const size_t n = static_cast<size_t>(E) * K;
  for (Status s : {expect("obs", in.obs_size(), n * obs_dim),
                   expect("global_state", in.global_state_size(), size_t(E) * state_dim),
                   expect("neighbours", in.neighbours_size(), n * K * nd),
                   expect("mask", in.mask_size(), n * K), expect("alive", in.alive_size(), n)})
    if (!s.ok()) return s;
  if (in.late_size() != 0)
    if (Status s = expect("late", in.late_size(), n); !s.ok()) return s;
  if (!in.final()) {
    for (Status s : {expect("actions", in.actions_size(), n),
                     expect("log_probs", in.log_probs_size(), n),
                     expect("rewards", in.rewards_size(), E)})
      if (!s.ok()) return s;
    for (int a : in.actions())
      if (a < 0 || a >= kNumActions) return Status::Error("rollout step: action out of range");
  }
  auto finite = [](const char* field, const auto& values) -> Status {
    for (float v : values)
      if (!std::isfinite(v)) return Status::Error(std::string("rollout step: non-finite ") + field);
    return Status::Ok();
  };
  for (Status s : {finite("observation", in.obs()), finite("global state", in.global_state()),
                   finite("neighbour feature", in.neighbours()), finite("mask", in.mask()),
                   finite("log-probability", in.log_probs()), finite("reward", in.rewards())})
    if (!s.ok()) return s;
  return Status::Ok();
}

Status CheckFleetFrame(const msg::FleetFrame& f) {
  const int users = f.user_x_m_size();
  if (f.nodes_size() < 1 || f.nodes_size() > 1025 || f.user_y_m_size() != users ||
      f.user_node_size() != users || f.actors_size() != f.nodes_size() - 1)
    return Status::Error("fleet frame of inconsistent sizes");
  for (int32_t node : f.user_node())
    if (node < -1 || node >= f.nodes_size())
      return Status::Error("fleet frame: a user served by node " + std::to_string(node) +
                           " of " + std::to_string(f.nodes_size()));
  return Status::Ok();
}

}  // namespace tag::wire
