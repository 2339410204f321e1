#include "common/wire_checks.h"

#include <cmath>
#include <string>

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
