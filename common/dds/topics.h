// Topic names of the wire contract: lower case, '/'-separated, one project
// prefix and a version (ROS 2 naming style).  Per-agent data is one keyed
// topic (key = agent index), not one topic per agent.
#ifndef COMMON_DDS_TOPICS_H_
#define COMMON_DDS_TOPICS_H_

namespace tag::topics {

inline constexpr const char* kObservations = "tag/v1/env/obs";      // envsim -> actor, key agent
inline constexpr const char* kActions = "tag/v1/actor/action";      // actor -> envsim, key agent
inline constexpr const char* kRollout = "tag/v1/env/rollout";       // envsim -> learner, key envsim
inline constexpr const char* kPolicy = "tag/v1/learner/policy";     // learner -> actors, latched
inline constexpr const char* kControl = "tag/v1/learner/control";   // learner -> envsims, latched

}  // namespace tag::topics

#endif  // COMMON_DDS_TOPICS_H_
