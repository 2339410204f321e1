// The live view's frame (idl/messages.proto FleetFrame): one environment
// after a slot - where every node is and whom it serves, where every user is,
// the slot's metrics, and envsim's view of each actor's health.
#ifndef SERVICES_ENVSIM_NODE_FLEET_FRAME_H_
#define SERVICES_ENVSIM_NODE_FLEET_FRAME_H_

#include <cstdint>
#include <string>
#include <vector>

#include "services/envsim/env/network_env.h"

namespace tag::msg {
class FleetFrame;
}  // namespace tag::msg

namespace tag::envsim {

struct ActorHealthView {
  bool present = false;
  uint64_t policy_version = 0;
  uint64_t missed_slots = 0;
  double round_trip_p50_us = 0, round_trip_p99_us = 0;
};

struct FleetFrameHeader {
  int envsim_id = 0;
  uint64_t iteration = 0;
  int64_t episode = 0;
  std::string phase;
};

// Fills `out` (cleared first) from `env` just after it stepped with `result`.
void EncodeFleetFrame(const UavNetworkEnv& env, const StepResult& result,
                      const FleetFrameHeader& header, const std::vector<ActorHealthView>& actors,
                      msg::FleetFrame* out);

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_NODE_FLEET_FRAME_H_
