// The kinds of DDS QoS the services use, named by what they are for.  Which
// topic gets which kind is decided once, in topics.h.
#ifndef COMMON_DDS_QOS_KIND_H_
#define COMMON_DDS_QOS_KIND_H_

namespace tag::dds {

enum class QosKind {
  kStream,     // reliable, volatile, keep-all (rollout)
  kLatched,    // reliable, transient-local, keep-last-1, exclusive ownership (the
               // learner's policy, control and progress): of several learners (a
               // standby that took over, a stopped one continued) readers take the
               // strongest live writer's samples of a key only
  kLiveStream, // kStream plus liveliness with the context's lease (an actor's alive
               // topic): the writer offers MANUAL_BY_TOPIC and its owner calls
               // AssertLiveliness()
  kLatest,     // reliable, volatile, keep-last-1 (obs): each sample supersedes the key's
               // last, so a reader that stops acking (a killed process, until its
               // participant's lease ends) never fills the writer's history and
               // blocks its writes (seen: keep-all with 400 unacked samples per key
               // refused the observation of a slot after an actor's replacement)
  kSnapshot,   // best effort, volatile, keep-last-1 (the live view): never blocks or
               // queues for a slow reader, a lost sample is simply superseded
};

}  // namespace tag::dds

#endif  // COMMON_DDS_QOS_KIND_H_
