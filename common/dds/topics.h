// Topic names of the wire contract: lower case, '/'-separated, one project
// prefix and a version (ROS 2 naming style).
//
// Observations go on one topic per agent (tag/v1/env/obs/<k>), so an actor
// receives and wakes for its own observations only: with the single keyed
// topic every actor took all K agents' samples each slot, and four actors on
// two cores made the obs -> action round trip's p99 about 2 ms (README,
// issue 4).  Actions stay one keyed topic: only envsim reads them.
//
// Each UAV's liveliness has a topic of its own (tag/v1/actor/alive/<k>), on
// which no sample is ever written: the actor asserts it every 100 ms
// (MANUAL_BY_TOPIC), and envsim reads a lapse on topic k as UAV k's node
// failure.  On the action writer, every answer re-armed the writer's lease
// on both sides' timed-event threads, 60-100 us of CPU a slot
// (docs/benchmarks.md).
#ifndef COMMON_DDS_TOPICS_H_
#define COMMON_DDS_TOPICS_H_

#include <string>

#include "common/dds/qos_kind.h"

namespace tag::topics {

inline constexpr const char* kObservationsPrefix = "tag/v1/env/obs/";  // + agent: envsim -> actor
inline constexpr const char* kActions = "tag/v1/actor/action";      // actor -> envsim, key agent
inline constexpr const char* kActorAlivePrefix = "tag/v1/actor/alive/";  // + agent: liveliness only
inline constexpr const char* kRollout = "tag/v1/env/rollout";       // envsim -> learner, key envsim
inline constexpr const char* kPolicy = "tag/v1/learner/policy";     // learner -> actors, latched
inline constexpr const char* kControl = "tag/v1/learner/control";   // learner -> envsims, latched
// The live view (services/monitor): envsim's environment 0 after each slot
// (best effort, keep-last-1) and the learner's progress after each update.
inline constexpr const char* kMonitor = "tag/v1/env/monitor";       // envsim -> monitor, key envsim
inline constexpr const char* kProgress = "tag/v1/learner/progress"; // learner -> monitor, latched

// The observation topic of agent k (its envelopes' key is k as well).
inline std::string ObservationTopic(int agent) {
  return kObservationsPrefix + std::to_string(agent);
}

// The liveliness topic of agent k's actor.
inline std::string ActorAliveTopic(int agent) { return kActorAlivePrefix + std::to_string(agent); }

// A topic with the QoS of its writers and of its readers, chosen here by
// what the topic carries; the services create their endpoints from these
// alone (DdsContext::Writer / Reader of a Topic), so no call site picks a QoS.
struct Topic {
  std::string name;
  dds::QosKind writer_qos, reader_qos;
};

// envsim -> actor k, a slot's observation. Written keep-last-1 (a reader
// that stops acking never blocks envsim's writes); read keep-all, so an
// actor's handler sees every slot's observation that arrives.
inline Topic Observations(int agent) {
  return {ObservationTopic(agent), dds::QosKind::kLatest, dds::QosKind::kStream};
}
// actor -> envsim, each answer counts.
inline Topic Actions() { return {kActions, dds::QosKind::kStream, dds::QosKind::kStream}; }
// actor k's liveliness: no sample, only its lease.
inline Topic ActorAlive(int agent) {
  return {ActorAliveTopic(agent), dds::QosKind::kLiveStream, dds::QosKind::kLiveStream};
}
// envsim -> learner, every step of a rollout, in order.
inline Topic Rollout() { return {kRollout, dds::QosKind::kStream, dds::QosKind::kStream}; }
// learner -> actors, envsims, monitor: the newest weights, commands and
// progress, kept for late joiners, the strongest learner's only.
inline Topic Policy() { return {kPolicy, dds::QosKind::kLatched, dds::QosKind::kLatched}; }
inline Topic Control() { return {kControl, dds::QosKind::kLatched, dds::QosKind::kLatched}; }
inline Topic Progress() { return {kProgress, dds::QosKind::kLatched, dds::QosKind::kLatched}; }
// envsim -> monitor, the live view: best effort, a lost frame is superseded.
inline Topic Monitor() { return {kMonitor, dds::QosKind::kSnapshot, dds::QosKind::kSnapshot}; }

}  // namespace tag::topics

#endif  // COMMON_DDS_TOPICS_H_
