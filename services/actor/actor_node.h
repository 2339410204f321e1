// ActorNode: one UAV agent's policy as a DDS service.
//
// Subscribes to its agent's observations (tag/v1/env/obs/<agent>, key = agent) and
// answers each with an action per environment (tag/v1/actor/action), sampled
// from the current weights (greedy when the envsim asks for evaluation).
// Adopts weights from tag/v1/learner/policy (latched: a late or restarted
// actor gets the newest at once); a blob that is invalid, of another
// architecture, or older than the weights it runs is refused with a log
// line and a counter, and the actor keeps what it had.  In synchronous
// training an observation names the minimum policy version: the actor
// answers only once it runs at least that version.  Its action writer
// asserts AUTOMATIC liveliness, so its death is a node failure to envsim.
#ifndef SERVICES_ACTOR_ACTOR_NODE_H_
#define SERVICES_ACTOR_ACTOR_NODE_H_

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "common/dds/dds.h"
#include "common/policy.h"
#include "common/status.h"

namespace tag::msg {
class Observations;
}

namespace tag::actor {

struct ActorOptions {
  int agent = 0;          // 0-based UAV index
  int num_agents = 4;     // K_U (fixes the observation size)
  int domain = 0;
  std::string profile_file;
  double liveliness_lease_s = 0.5;
  uint64_t seed = 0;
};

struct ActorCounters {
  uint64_t answered = 0, policies_adopted = 0, policies_refused = 0, bad_observations = 0;
};

class ActorNode {
 public:
  Status Configure(const ActorOptions& opt);
  // Serves until Stop().
  void Run();
  void Stop();
  const ActorCounters& counters() const { return counters_; }
  uint64_t policy_version() const { return policy_.empty() ? 0 : policy_.version(); }

 private:
  void HandlePolicy(const dds::Sample& s);
  void Answer(const msg::Observations& obs);

  ActorOptions opt_;
  MlpArch arch_;
  MlpPolicy policy_;
  double epsilon_ = 0.0;  // > 0: QMIX weights, acted epsilon-greedy
  dds::DdsContext dds_;
  std::unique_ptr<dds::EnvelopeReader> obs_reader_, policy_reader_;
  std::unique_ptr<dds::EnvelopeWriter> action_writer_;
  std::map<uint32_t, std::string> pending_;  // per envsim: the newest unanswered observation
  std::atomic<bool> stop_{false};
  ActorCounters counters_;
};

}  // namespace tag::actor

#endif  // SERVICES_ACTOR_ACTOR_NODE_H_
