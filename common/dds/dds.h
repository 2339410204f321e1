// Thin Fast DDS 2.9 helpers shared by the services: a participant made from
// the project's XML profile (deploy/qos/*.xml: transports, discovery,
// leases), and writers/readers of the one topic type, tag::wire::Envelope,
// whose payload is a protobuf message (idl/).
//
// Readers do no work on middleware threads unless asked to: their listener
// queues samples and liveliness events for the service's own thread, or
// hands samples to a handler the service gave (the actor's answer path).
// Every received envelope is checked by Decode(): a wrong schema version or a
// payload that does not parse is dropped and counted per kind.
//
//   DdsContext dds;
//   Status s = dds.Init(domain_id, "deploy/qos/local.xml", "tag-envsim");
//   auto obs = dds.Writer(topics::ObservationTopic(agent), QosKind::kStream);
//   obs->Write(agent, msg);                      // msg: any protobuf message
#ifndef COMMON_DDS_DDS_H_
#define COMMON_DDS_DDS_H_

#include <google/protobuf/message_lite.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/run_summary.h"
#include "common/dds/qos_kind.h"
#include "common/dds/topics.h"
#include "common/status.h"

namespace eprosima::fastdds::dds {
class DomainParticipant;
class Publisher;
class Subscriber;
class Topic;
class DataWriter;
class DataReader;
class DataWriterQos;
class DataReaderQos;
}  // namespace eprosima::fastdds::dds

namespace tag::dds {

// Bumped whenever idl/ changes incompatibly.
inline constexpr uint32_t kSchemaVersion = 1;

// The QoS of DdsContext::Writer and Reader for `kind` (`lease_s`: the
// liveliness lease of kLiveStream).
eprosima::fastdds::dds::DataWriterQos WriterQos(QosKind kind, double lease_s,
                                                uint32_t ownership_strength = 0);
eprosima::fastdds::dds::DataReaderQos ReaderQos(QosKind kind, double lease_s);

// A received envelope: its key, the writer it came from, and the payload.
struct Sample {
  uint32_t key = 0;
  uint32_t schema_version = 0;
  uint64_t seq = 0;
  std::string payload;
  uint64_t writer = 0;       // hash of the publication handle: identifies the sender
  uint64_t participant = 0;  // hash of its GUID prefix: the sender's participant
  std::chrono::steady_clock::time_point received;  // when the listener took it from DDS
};

// A change of a remote writer's liveliness, seen by a reader.
struct LivelinessEvent {
  uint64_t writer = 0;
  uint64_t participant = 0;  // as in Sample
  bool alive = false;
};

// Counts of dropped messages, by reason; logged once per reason and topic.
struct DropCounters {
  std::atomic<uint64_t> bad_version{0}, bad_payload{0}, bad_content{0};
};

class EnvelopeWriter {
 public:
  ~EnvelopeWriter();
  // Serialises `msg` into an envelope with key `key`; false if DDS refused.
  bool Write(uint32_t key, const google::protobuf::MessageLite& msg);
  bool WriteRaw(uint32_t key, uint32_t schema_version, const std::string& payload);
  // Number of matched readers.
  int Matched() const;
  // Waits up to `timeout` until every matched reader has acknowledged every
  // sample written (reliable topics); false at the timeout.
  bool WaitForAcknowledgments(std::chrono::steady_clock::duration timeout);
  // Asserts this writer's liveliness (kLiveStream): a process that stops
  // doing so, dead or hung, is reported not alive one lease later.
  void AssertLiveliness();

 private:
  friend class DdsContext;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  uint64_t seq_ = 0;
};

class EnvelopeReader;
// Called on a middleware thread with each received sample and its reader
// (see DdsContext::Reader); it must be quick and must not block on DDS.
using SampleHandler = std::function<void(EnvelopeReader&, Sample)>;

class EnvelopeReader {
 public:
  ~EnvelopeReader();
  // Waits up to `timeout` for the next sample (liveliness events do not wake
  // it: callers that watch liveliness poll TakeLiveliness between takes).
  std::optional<Sample> Take(std::chrono::steady_clock::duration timeout);
  // The next sample if one is queued, without waiting (no system call: polled
  // every slot).
  std::optional<Sample> TryTake();
  // Waits up to `timeout` until at least `want` samples are queued, then
  // returns every queued sample (fewer, or none, at the timeout).  The
  // waiter is woken once, not once per sample: envsim waits for K actions.
  std::vector<Sample> TakeAtLeast(size_t want, std::chrono::steady_clock::duration timeout);
  // Liveliness changes since the last call.
  std::deque<LivelinessEvent> TakeLiveliness();
  // From now on, keep the writers matched (alive true) and unmatched (false),
  // for TakeMatches: a writer unmatched and matched again was out of reach
  // for longer than its participant's lease (a partition), and what it
  // wrote meanwhile on a volatile topic is lost.
  void WatchMatches();
  std::deque<LivelinessEvent> TakeMatches();
  // Wakes a waiting Take (e.g. to stop).
  void Interrupt();
  int Matched() const;
  const std::string& topic() const { return topic_; }
  DropCounters& drops() { return *drops_; }

  // Decodes a sample's payload into `msg`, counting and logging (once per
  // reason) what it drops.  `what` names the message kind in the log.
  template <typename Msg>
  bool Decode(const Sample& s, Msg* msg) {
    if (s.schema_version != kSchemaVersion) return Drop(&drops_->bad_version, "schema version");
    if (!msg->ParseFromString(s.payload)) return Drop(&drops_->bad_payload, "unparsable payload");
    return true;
  }
  // Counts a message whose content is inconsistent (wrong sizes, indices).
  bool DropBadContent(const std::string& why) { return Drop(&drops_->bad_content, why); }

 private:
  std::optional<Sample> PopFrontLocked();  // mu_ held
  friend class DdsContext;
  class Listener;
  bool Drop(std::atomic<uint64_t>* counter, const std::string& why);
  void Push(Sample s);
  void PushLiveliness(LivelinessEvent e);
  void PushMatch(LivelinessEvent e);

  std::string topic_;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  std::unique_ptr<Listener> listener_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Sample> queue_;
  std::deque<LivelinessEvent> liveliness_;
  std::deque<LivelinessEvent> matches_;
  size_t wake_at_ = 1;            // queue size that wakes the waiter
  SampleHandler handler_;         // set: samples go to it, not to the queue
  bool watch_liveliness_ = false;  // kLiveStream readers only
  bool watch_matches_ = false;     // since WatchMatches()
  bool interrupted_ = false;
  std::mutex log_mu_;
  std::map<std::string, bool> logged_;
  // Shared with the context, whose DropReport outlives the reader.
  std::shared_ptr<DropCounters> drops_ = std::make_shared<DropCounters>();
};

class DdsContext {
 public:
  DdsContext() = default;
  ~DdsContext();
  DdsContext(const DdsContext&) = delete;
  DdsContext& operator=(const DdsContext&) = delete;

  // Loads `profile_file` (a Fast DDS XML profiles file; empty: Fast DDS
  // defaults, which multicast on every interface - the services refuse that)
  // and creates a participant named `name` on `domain`.
  Status Init(int domain, const std::string& profile_file, const std::string& name,
              double liveliness_lease_s = 0.5);
  // An endpoint of one of the wire contract's topics, with the QoS that
  // topics.h gives it: what the services use.
  // `ownership_strength` ranks the writers of a kLatched key (DDS exclusive
  // ownership): the strongest live one is heard.
  std::unique_ptr<EnvelopeWriter> Writer(const topics::Topic& topic, uint32_t ownership_strength = 0) {
    return Writer(topic.name, topic.writer_qos, ownership_strength);
  }
  std::unique_ptr<EnvelopeReader> Reader(const topics::Topic& topic, SampleHandler handler = {}) {
    return Reader(topic.name, topic.reader_qos, std::move(handler));
  }
  // Any topic with a QoS of the caller's (the tests of the QoS kinds).
  std::unique_ptr<EnvelopeWriter> Writer(const std::string& topic, QosKind kind,
                                         uint32_t ownership_strength = 0);
  // Samples are queued for Take, or, with a `handler`, handed to it on the
  // middleware's receive thread as they arrive: that saves a thread wake-up
  // and a context switch per sample, which dominate the actor's CPU on a
  // loaded 2-core VM (perf: 46 % of it in futex wake-ups and task switches).
  std::unique_ptr<EnvelopeReader> Reader(const std::string& topic, QosKind kind,
                                         SampleHandler handler = {});
  // One line per reader this context made, in creation order: what it
  // dropped, by reason ("dds drops on TOPIC: V of another schema version,
  // P unparsable, C of bad content").  The services print it when they stop.
  std::vector<std::string> DropReport() const;
  // The same counts, per reader's topic (a topic read twice adds up):
  // the drops of a summary.json.
  struct TopicDrops {
    uint64_t schema_version = 0, unparsable = 0, bad_content = 0;
    TopicDrops& operator+=(const TopicDrops& o) {
      schema_version += o.schema_version;
      unparsable += o.unparsable;
      bad_content += o.bad_content;
      return *this;
    }
  };
  std::map<std::string, TopicDrops> DropCounts() const;
  // One DropReport line (for counts kept past a context, as the monitor's
  // over its rejoins).
  static std::string DropLine(const std::string& topic, const TopicDrops& d);
  // Adds DropCounts to a summary's "drops" (every reader's topic, zeros too).
  void AddDropsTo(RunSummary* summary) const;
  // The same for counts kept past a context (the monitor's over its rejoins).
  static void AddDropsTo(const std::map<std::string, TopicDrops>& drops, RunSummary* summary);
  // The participant id claimed for a shared-memory profile (-1: none, Fast
  // DDS chose; see Init).
  int claimed_participant_id() const { return claimed_id_; }

  // Watches, on a thread of its own, for this process being frozen (SIGSTOP,
  // starved of CPU) for longer than its participant's lease less one lease
  // announcement: the others have then dropped it while it kept them, and
  // Fast DDS 2.9 does not mend that one-sided drop (seen in the fault soak:
  // an actor paused 1.2 s had its actions never acknowledged again; a
  // learner's commands never reached an envsim paused 2.5 s, and the run
  // stalled).  Then, once, it logs and calls `on_frozen` (it must be quick:
  // a service's Stop); frozen() tells the process to exit with kExitFrozen
  // so that the supervisor starts a fresh one.  Call after Init.  The log
  // line ends with `then` (the monitor rejoins instead of exiting).
  void WatchForFreezes(std::function<void()> on_frozen,
                       const std::string& then = "it stops to be started afresh");
  bool frozen() const { return frozen_.load(); }
  // How long a freeze may last unnoticed by the others (0 before Init).
  std::chrono::milliseconds freeze_limit() const { return freeze_limit_; }

 private:
  eprosima::fastdds::dds::Topic* TopicFor(const std::string& name);
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  std::vector<std::pair<std::string, std::shared_ptr<const DropCounters>>> reader_drops_;
  double lease_s_ = 0.5;
  int domain_ = 0;
  int claimed_id_ = -1;  // shared memory: the participant id this process claimed
  std::string name_;
  std::chrono::milliseconds freeze_limit_{0};
  std::atomic<bool> frozen_{false};
  std::mutex watch_mu_;
  std::condition_variable watch_cv_;
  bool watch_stop_ = false;
  std::thread watch_;
};

// The exit status of a service that found itself frozen past its lease
// (DdsContext::WatchForFreezes): not 0, so the supervisor restarts it.
inline constexpr int kExitFrozen = 3;

// Hash of a publication handle, the `writer` of Sample and LivelinessEvent.
uint64_t WriterId(const unsigned char* handle_bytes, size_t n);

}  // namespace tag::dds

#endif  // COMMON_DDS_DDS_H_
