// ActorNode: one UAV agent's policy as a DDS service.
//
// Subscribes to its agent's observations (tag/v1/env/obs/<agent>, key = agent) and
// answers each with an action per environment (tag/v1/actor/action), sampled
// from the current weights (greedy when the envsim asks for evaluation).
// It answers on the DDS receive thread, as the observation arrives: a hop to
// a thread of its own cost a wake-up and a context switch per slot.
// Adopts weights from tag/v1/learner/policy (latched: a late or restarted
// actor gets the newest at once); a blob that is invalid, of another
// architecture, or older than the weights it runs is refused with a log
// line and a counter, and the actor keeps what it had.  In synchronous
// training an observation names the minimum policy version: the actor
// answers only once it runs at least that version.  Its UAV's liveliness
// has a writer of its own (tag/v1/actor/alive/<agent>, MANUAL_BY_TOPIC, no
// samples): the main thread asserts it every 50 ms, unless a handler has
// been stuck for 200 ms.  So its death, or a hang, is a node failure to
// envsim; the actions go on a plain reliable writer.
// A process serves one UAV or several (actor --agents-range), each on a node
// of its own, all on the participant the process owns (services/actor/actor_main.cc).
#ifndef SERVICES_ACTOR_ACTOR_NODE_H_
#define SERVICES_ACTOR_ACTOR_NODE_H_

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/dds/dds.h"
#include "common/policy.h"
#include "common/status.h"
#include "messages.pb.h"

namespace tag::actor {

struct ActorOptions {
  int agent = 0;          // 0-based UAV index
  int num_agents = 4;     // K_U (fixes the observation size)
  int domain = 0;
  std::string profile_file;
  double liveliness_lease_s = 0.5;
  uint64_t seed = 0;
  std::string policy_arch = "mlp";  // the weights it accepts: mlp or attention
  std::string policy_file;          // weights to run from the start (a PolicyBlob file)
  // Fault injection (tests): after this many answers, receive nothing more
  // while liveliness stays asserted: the symptom of a wedged transport.
  // -1: never.
  int64_t deaf_after_answers = -1;
  // Fault injection (tests): the answer after this many is held 2 s on its
  // receive thread, once: a hung answer path. -1: never.
  int64_t stall_after_answers = -1;
};

struct ActorCounters {
  uint64_t answered = 0, policies_adopted = 0, policies_refused = 0, bad_observations = 0;
  // The largest time between two liveliness assertions, as seen when it
  // ended: how close to the lease this actor came.
  double max_liveliness_gap_ms = 0;
  // Per answer: from the observation's arrival to the actions written (us).
  std::vector<float> answer_us;
  double AnswerQuantileUs(double q) const;
};

class ActorNode {
 public:
  // Makes the node's readers and writer on `dds`, which must outlive it.
  Status Configure(const ActorOptions& opt, dds::DdsContext* dds);
  // Asserts the UAV's liveliness when due; the process calls it for each
  // node every few milliseconds (the readers' handlers do the answering).
  void Tick();
  ActorCounters counters() const;
  uint64_t policy_version() const;

 private:
  static constexpr size_t kMaxLatencySamples = 1 << 20;
  // Both run on DDS receive threads, under mu_.
  void HandlePolicy(dds::EnvelopeReader& reader, const dds::Sample& s);
  void HandleObservation(dds::EnvelopeReader& reader, const dds::Sample& s);
  // Whether the weights it runs may answer `o` (its minimum version and
  // learner start); else `o` waits for newer weights.
  bool Answerable(const msg::Observations& o) const;
  void Answer(const msg::Observations& obs, std::chrono::steady_clock::time_point received);

  ActorOptions opt_;
  PolicyArch arch_;
  mutable std::mutex mu_;  // the readers' handlers may run on different threads
  ActorPolicy policy_;
  uint64_t learner_instance_ = 0;  // Policy.learner_instance of the weights it runs
  double epsilon_ = 0.0;  // > 0: QMIX weights, acted epsilon-greedy
  std::vector<float> log_probs_;
  // Per envsim: the newest observation waiting for newer weights.
  std::map<uint32_t, msg::Observations> pending_;
  ActorCounters counters_;
  std::atomic<int64_t> handler_busy_since_{0};  // a handler's start while it runs, else 0
  std::chrono::steady_clock::time_point next_assert_{};
  int64_t last_assert_ = 0;  // steady_clock ticks of the last assertion
  std::atomic<int64_t> max_gap_ticks_{0};
  bool hung_logged_ = false;
  bool stalled_ = false;  // the injected stall happened
  // Declared last, destroyed first: no handler runs once the readers are gone.
  std::unique_ptr<dds::EnvelopeWriter> action_writer_, alive_writer_;
  std::unique_ptr<dds::EnvelopeReader> obs_reader_, policy_reader_;
};

}  // namespace tag::actor

#endif  // SERVICES_ACTOR_ACTOR_NODE_H_
