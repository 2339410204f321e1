// What a receiver checks in a message of the wire contract
// (idl/messages.proto) before it reads a field: sizes consistent with its
// run, indices in range, numbers finite.  The service nodes run these on
// every sample they decode (a failed check is a "bad content" drop); the wire
// fuzzer (tests/fuzz/wire_fuzz.cc) checks that whatever passes them is safe
// to read.  Both sides of each topic include this one file.
#ifndef COMMON_WIRE_CHECKS_H_
#define COMMON_WIRE_CHECKS_H_

#include <cstdint>

#include "common/status.h"
#include "messages.pb.h"

namespace tag::wire {

// Observations that agent `agent` may act on: sent with its key and for it,
// 1 to 4096 environments of `obs_dim` finite numbers each, one alive flag per
// environment.
Status CheckObservations(const msg::Observations& o, uint32_t key, int agent, int obs_dim);

// Actions of one of `num_agents` agents (the envelope's key names it too),
// one per environment of `num_envs`, each in [0, num_actions) with a finite
// log-probability.
Status CheckActions(const msg::Actions& a, uint32_t key, int num_envs, int num_agents,
                    int num_actions);

// A rollout step of an envsim with `num_envs` x `num_agents` entries of
// `obs_dim` / `state_dim` and `num_agents` neighbour slots of `neighbour_dim`
// features per entry (the final step carries no actions), actions in range
// and every number finite: what a step must be before anything reads it.
Status CheckRolloutStep(const msg::RolloutStep& in, int num_envs, int num_agents, int obs_dim,
                        int state_dim, int neighbour_dim);

// A fleet frame the monitor can draw: the GBS and 0 to 1024 UAVs, one health
// entry per UAV, users with both coordinates and a serving node that is -1
// (none) or one of the nodes.
Status CheckFleetFrame(const msg::FleetFrame& f);

}  // namespace tag::wire

#endif  // COMMON_WIRE_CHECKS_H_
