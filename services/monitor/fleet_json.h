// The monitor's channels: what a FleetFrame (envsim) and a LearnerProgress
// (learner) become on the Foxglove WebSocket, as JSON, with the JSON Schema
// each channel advertises.  Positions are rounded to 0.1 m and rates to
// whole numbers: the page needs no more, and the frames stay small.
#ifndef SERVICES_MONITOR_FLEET_JSON_H_
#define SERVICES_MONITOR_FLEET_JSON_H_

#include <string>
#include <vector>

#include "services/monitor/foxglove_server.h"

namespace tag::msg {
class FleetFrame;
class LearnerProgress;
}  // namespace tag::msg

namespace tag::monitor {

// The channels in advertise order: /fleet, /users, /metrics, /health, /learner.
std::vector<ChannelInfo> MonitorChannels();

// /fleet: the GBS and UAVs (position, altitude, alive, users served).
std::string FleetJson(const msg::FleetFrame& f);
// /users: every user's position and serving node (0: GBS, k + 1: UAV k).
std::string UsersJson(const msg::FleetFrame& f);
// /metrics: the slot's coverage, Jain, handoffs, reward, energy efficiency.
std::string MetricsJson(const msg::FleetFrame& f);
// /health: each actor's liveliness, policy version, missed slots, round trip.
std::string HealthJson(const msg::FleetFrame& f);
// /learner: the learner's progress after an update.
std::string LearnerJson(const msg::LearnerProgress& p);

}  // namespace tag::monitor

#endif  // SERVICES_MONITOR_FLEET_JSON_H_
