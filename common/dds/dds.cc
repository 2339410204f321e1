#include "common/dds/dds.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <iterator>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/common/GuidPrefix_t.hpp>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <spdlog/spdlog.h>

#include "common/dds/thread_id_cache.h"
#include "envelopePubSubTypes.h"

namespace tag::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::Duration_t;
using eprosima::fastrtps::types::ReturnCode_t;

uint64_t WriterId(const unsigned char* b, size_t n) {
  uint64_t h = 1469598103934665603ULL;
  for (size_t i = 0; i < n; ++i) {
    h ^= b[i];
    h *= 1099511628211ULL;
  }
  return h;
}

namespace {

uint64_t HandleId(const fdds::InstanceHandle_t& h) { return WriterId(h.value, sizeof(h.value)); }
// A handle is its writer's GUID: the participant's 12-byte prefix, then the entity id.
uint64_t ParticipantId(const fdds::InstanceHandle_t& h) {
  return WriterId(h.value, eprosima::fastrtps::rtps::GuidPrefix_t::size);
}

bool UsesSharedMemory(const fdds::DomainParticipantQos& q) {
  for (const auto& t : q.transport().user_transports)
    if (std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(t))
      return true;
  return false;
}

// Participant ids a shared-memory participant may take: its ports are
// 7410 + 250 domain + 2 id (+1), and deploy/qos/local_shm.xml's initial
// peers cover this many ids.
constexpr int kMaxParticipantIds = 120;

std::string ClaimPath(int domain, int id) {
  return "/dev/shm/tag-participant-d" + std::to_string(domain) + "-" + std::to_string(id);
}

// With shared memory a participant's ports are named after its id, and
// Fast DDS gives a new process the lowest free id: the one a SIGKILLed
// process left, whose port it had left wedged (Fast DDS 2.9; a restart
// then received nothing either).  So each process claims an id no process
// of this domain has used since the last cleanup (a file created
// exclusively; a clean exit gives it back, a SIGKILL leaves it claimed)
// whose port file is not there.  -1: none left.
int ClaimFreshParticipantId(int domain) {
  for (int id = 0; id < kMaxParticipantIds; ++id) {
    const int port = 7410 + 250 * domain + 2 * id;
    if (access(("/dev/shm/fastrtps_port" + std::to_string(port)).c_str(), F_OK) == 0) continue;
    const int fd = open(ClaimPath(domain, id).c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
    if (fd < 0) continue;  // EEXIST: claimed (alive, or killed)
    const std::string pid = std::to_string(getpid()) + "\n";
    (void)!write(fd, pid.data(), pid.size());
    close(fd);
    return id;
  }
  return -1;
}

// Keys per topic (the agents of tag/v1/actor/action).  Fast DDS's default
// is 10 instances per reader: with 16 UAVs the actions of the 6 agents whose
// keys came last were rejected by envsim's reader, so every slot missed
// their deadline (issue "Learner twice as fast ...", measured at K_U = 16).
constexpr int32_t kMaxInstances = 1024;          // the actor's --agents range
constexpr int32_t kMaxSamplesPerInstance = 400;  // Fast DDS's default

template <typename Qos>
void ApplyKind(Qos& q, QosKind kind, double lease_s) {
  q.resource_limits().max_instances = kMaxInstances;
  q.resource_limits().max_samples_per_instance = kMaxSamplesPerInstance;
  q.resource_limits().max_samples = kMaxInstances * kMaxSamplesPerInstance;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.endpoint().history_memory_policy =
      eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;  // payloads vary in size
  if (kind == QosKind::kSnapshot) {
    q.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
    q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 1;
  } else if (kind == QosKind::kLatest) {
    q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 1;
  } else if (kind == QosKind::kLatched) {
    q.ownership().kind = fdds::EXCLUSIVE_OWNERSHIP_QOS;
    q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 1;
  } else {
    q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  }
  if (kind == QosKind::kLiveStream) {
    q.liveliness().kind = fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
    q.liveliness().lease_duration = Duration_t(lease_s);
  }
}

}  // namespace

class EnvelopeReader::Listener : public fdds::DataReaderListener {
 public:
  explicit Listener(EnvelopeReader* owner) : owner_(owner) {}
  void on_data_available(fdds::DataReader* reader) override {
    tag::wire::Envelope e;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&e, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      Sample s;
      s.key = e.key();
      s.schema_version = e.schema_version();
      s.seq = e.seq();
      s.payload.assign(e.payload().begin(), e.payload().end());
      s.writer = HandleId(info.publication_handle);
      s.participant = ParticipantId(info.publication_handle);
      s.received = std::chrono::steady_clock::now();
      owner_->Push(std::move(s));
    }
  }
  void on_liveliness_changed(fdds::DataReader*,
                             const fdds::LivelinessChangedStatus& st) override {
    // A writer that stops asserting liveliness moves from alive to not-alive;
    // one that is unmatched while alive (its participant's lease ran out)
    // only leaves the alive count.  Both are a loss.
    const uint64_t w = HandleId(st.last_publication_handle);
    const uint64_t p = ParticipantId(st.last_publication_handle);
    if (st.not_alive_count_change > 0 || st.alive_count_change < 0)
      owner_->PushLiveliness({w, p, false});
    else if (st.alive_count_change > 0)
      owner_->PushLiveliness({w, p, true});
  }
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& st) override {
    if (st.current_count_change == 0) return;
    owner_->PushMatch({HandleId(st.last_publication_handle),
                       ParticipantId(st.last_publication_handle), st.current_count_change > 0});
  }

 private:
  EnvelopeReader* owner_;
};

EnvelopeWriter::~EnvelopeWriter() {
  if (publisher_ && writer_) publisher_->delete_datawriter(writer_);
}

bool EnvelopeWriter::WriteRaw(uint32_t key, uint32_t schema_version, const std::string& payload) {
  tag::wire::Envelope e;
  e.key(key);
  e.schema_version(schema_version);
  e.seq(++seq_);
  e.payload(std::vector<uint8_t>(payload.begin(), payload.end()));
  return writer_->write(&e);
}

bool EnvelopeWriter::Write(uint32_t key, const google::protobuf::MessageLite& msg) {
  return WriteRaw(key, kSchemaVersion, msg.SerializeAsString());
}

void EnvelopeWriter::AssertLiveliness() { writer_->assert_liveliness(); }

int EnvelopeWriter::Matched() const {
  fdds::PublicationMatchedStatus st;
  writer_->get_publication_matched_status(st);
  return st.current_count;
}

bool EnvelopeWriter::WaitForAcknowledgments(std::chrono::steady_clock::duration timeout) {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count();
  const Duration_t wait(static_cast<int32_t>(ns / 1000000000),
                              static_cast<uint32_t>(ns % 1000000000));
  return writer_->wait_for_acknowledgments(wait) == ReturnCode_t::RETCODE_OK;
}

EnvelopeReader::~EnvelopeReader() {
  if (subscriber_ && reader_) {
    reader_->set_listener(nullptr);
    subscriber_->delete_datareader(reader_);
  }
}

void EnvelopeReader::Push(Sample s) {
  if (handler_) {
    handler_(*this, std::move(s));
    return;
  }
  bool wake;
  {
    std::lock_guard<std::mutex> lk(mu_);
    queue_.push_back(std::move(s));
    wake = queue_.size() >= wake_at_;
  }
  if (wake) cv_.notify_all();
}

void EnvelopeReader::PushLiveliness(LivelinessEvent e) {
  // Only readers that watch liveliness keep events; others would collect
  // them unread (every writer's match and unmatch is a liveliness change).
  std::lock_guard<std::mutex> lk(mu_);
  if (watch_liveliness_) liveliness_.push_back(e);
}

void EnvelopeReader::PushMatch(LivelinessEvent e) {
  std::lock_guard<std::mutex> lk(mu_);
  if (watch_matches_) matches_.push_back(e);
}

void EnvelopeReader::WatchMatches() {
  std::lock_guard<std::mutex> lk(mu_);
  watch_matches_ = true;
}

std::deque<LivelinessEvent> EnvelopeReader::TakeMatches() {
  std::lock_guard<std::mutex> lk(mu_);
  std::deque<LivelinessEvent> out;
  out.swap(matches_);
  return out;
}

std::optional<Sample> EnvelopeReader::Take(std::chrono::steady_clock::duration timeout) {
  std::unique_lock<std::mutex> lk(mu_);
  // Not woken by liveliness events: a reader that never drains them (an
  // actor's observations, after an envsim restart) spun here at full CPU.
  wake_at_ = 1;
  cv_.wait_for(lk, timeout, [&] { return !queue_.empty() || interrupted_; });
  return PopFrontLocked();
}

std::optional<Sample> EnvelopeReader::TryTake() {
  std::lock_guard<std::mutex> lk(mu_);
  return PopFrontLocked();
}

std::optional<Sample> EnvelopeReader::PopFrontLocked() {
  if (queue_.empty()) return std::nullopt;
  Sample s = std::move(queue_.front());
  queue_.pop_front();
  return s;
}

std::vector<Sample> EnvelopeReader::TakeAtLeast(size_t want,
                                                std::chrono::steady_clock::duration timeout) {
  std::unique_lock<std::mutex> lk(mu_);
  wake_at_ = std::max<size_t>(want, 1);
  cv_.wait_for(lk, timeout, [&] { return queue_.size() >= wake_at_ || interrupted_; });
  wake_at_ = 1;
  std::vector<Sample> out(std::make_move_iterator(queue_.begin()),
                          std::make_move_iterator(queue_.end()));
  queue_.clear();
  return out;
}

std::deque<LivelinessEvent> EnvelopeReader::TakeLiveliness() {
  std::lock_guard<std::mutex> lk(mu_);
  std::deque<LivelinessEvent> out;
  out.swap(liveliness_);
  return out;
}

void EnvelopeReader::Interrupt() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    interrupted_ = true;
  }
  cv_.notify_all();
}

int EnvelopeReader::Matched() const {
  fdds::SubscriptionMatchedStatus st;
  reader_->get_subscription_matched_status(st);
  return st.current_count;
}

bool EnvelopeReader::Drop(std::atomic<uint64_t>* counter, const std::string& why) {
  ++*counter;
  std::lock_guard<std::mutex> lk(log_mu_);
  if (!logged_[why]) {
    logged_[why] = true;
    spdlog::warn("{}: dropped a message ({}); further drops of this kind are only counted",
                 topic_, why);
  }
  return false;
}

DdsContext::~DdsContext() {
  if (watch_.joinable()) {
    {
      std::lock_guard<std::mutex> lk(watch_mu_);
      watch_stop_ = true;
    }
    watch_cv_.notify_all();
    watch_.join();
  }
  if (participant_) {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  if (claimed_id_ >= 0) unlink(ClaimPath(domain_, claimed_id_).c_str());  // its ports are sound
}

Status DdsContext::Init(int domain, const std::string& profile_file, const std::string& name,
                        double liveliness_lease_s) {
  lease_s_ = liveliness_lease_s;
  if (!ThreadIdCacheInstalled())
    spdlog::warn("dds: syscall() is libc's, not thread_id_cache.cc's: each of Fast DDS's lock "
                 "checks costs a system call");
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (profile_file.empty())
    return Status::Error("a Fast DDS profile file is required (deploy/qos/local.xml keeps "
                         "traffic on this machine)");
  if (factory->load_XML_profiles_file(profile_file) != ReturnCode_t::RETCODE_OK)
    return Status::Error("cannot load Fast DDS profiles from '" + profile_file + "'");
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile("tag_participant", qos) !=
      ReturnCode_t::RETCODE_OK)
    return Status::Error("'" + profile_file + "' has no participant profile 'tag_participant'");
  qos.name(name);
  if (UsesSharedMemory(qos) && qos.wire_protocol().participant_id < 0) {
    claimed_id_ = ClaimFreshParticipantId(domain);
    if (claimed_id_ < 0)
      return Status::Error("no fresh DDS participant id left on domain " + std::to_string(domain) +
                           " (" + std::to_string(kMaxParticipantIds) +
                           " claimed since the last cleanup of /dev/shm/tag-participant-d" +
                           std::to_string(domain) + "-*)");
    domain_ = domain;
    qos.wire_protocol().participant_id = claimed_id_;
  }
  participant_ = factory->create_participant(domain, qos);
  if (!participant_) return Status::Error("cannot create a DDS participant on domain " +
                                          std::to_string(domain));
  name_ = name;
  // The others drop this participant when no announcement of it came for a
  // lease; the last one may have gone out up to a period before a freeze.
  const auto& discovery = qos.wire_protocol().builtin.discovery_config;
  const auto to_ms = [](const Duration_t& d) {
    return std::chrono::milliseconds(static_cast<int64_t>(d.seconds) * 1000 + d.nanosec / 1000000);
  };
  freeze_limit_ = std::max(std::chrono::milliseconds(100),
                           to_ms(discovery.leaseDuration) -
                               to_ms(discovery.leaseDuration_announcementperiod));
  fdds::TypeSupport type(new tag::wire::EnvelopePubSubType());
  if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK)
    return Status::Error("cannot register the Envelope type");
  return Status::Ok();
}

void DdsContext::WatchForFreezes(std::function<void()> on_frozen, const std::string& then) {
  watch_ = std::thread([this, on_frozen = std::move(on_frozen), then] {
    constexpr auto kTick = std::chrono::milliseconds(50);
    std::unique_lock<std::mutex> lk(watch_mu_);
    auto last = std::chrono::steady_clock::now();
    while (!watch_cv_.wait_for(lk, kTick, [this] { return watch_stop_; })) {
      const auto now = std::chrono::steady_clock::now();
      const auto gap = std::chrono::duration_cast<std::chrono::milliseconds>(now - last);
      last = now;
      if (gap <= freeze_limit_) continue;
      spdlog::error("{}: this process was frozen for {} ms, longer than the {} ms the other "
                    "participants wait for its announcements: they have dropped it; {}",
                    name_, gap.count(), freeze_limit_.count(), then);
      frozen_ = true;
      on_frozen();
      return;
    }
  });
}

fdds::Topic* DdsContext::TopicFor(const std::string& name) {
  auto it = topics_.find(name);
  if (it != topics_.end()) return it->second;
  fdds::Topic* t =
      participant_->create_topic(name, "tag::wire::Envelope", fdds::TOPIC_QOS_DEFAULT);
  topics_[name] = t;
  return t;
}

fdds::DataWriterQos WriterQos(QosKind kind, double lease_s, uint32_t ownership_strength) {
  fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
  ApplyKind(q, kind, lease_s);
  q.ownership_strength().value = ownership_strength;
  if (kind == QosKind::kLiveStream) {
    // AUTOMATIC liveliness was only ever lost with the participant (its 1 s
    // lease), never at the 0.5 s writer lease; asserted by the actor itself,
    // it lapses one lease after the process stops.
    q.liveliness().kind = fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
    // Ten announcements a lease: a live actor is declared dead only if all
    // ten are lost (at 20 % loss, 0.2^10); with three (0.3 of the lease)
    // two live actors were lost in 16 episodes at 20 % loss.
    q.liveliness().announcement_period = Duration_t(lease_s * 0.1);
  }
  // A lost datagram of a lone sample (a slot's observation) is only noticed
  // at the writer's next heartbeat: 3 s by default, 5 ms here (a slot's
  // round trip is about 0.3 ms). Under 5 % loss on every link a run took
  // 5.9x its time without loss at 50 ms, 2.1x at 5 ms (docs/benchmarks.md).
  q.reliable_writer_qos().times.heartbeatPeriod = Duration_t(0.005);
  // After sending a sample, a writer ignores the reader's NACKs of it for
  // this long (the sample may still be on its way).  With Fast DDS's default,
  // 0, the timer that ends it was armed, and the event thread woken, by
  // every sample to every reader; it then fought the writing thread for the
  // writer's lock: envsim made 17.8 context switches a slot, 4.2 since.
  // With 5 ms one arming covers the samples of 5 ms (several slots), and a
  // lost sample is sent again within about two heartbeats (dds_repair_test).
  q.reliable_writer_qos().times.nackSupressionDuration = Duration_t(0.005);
  // A NACK is answered at once (Fast DDS waits 5 ms to batch the repairs).
  q.reliable_writer_qos().times.nackResponseDelay = Duration_t(0.0);
  return q;
}

fdds::DataReaderQos ReaderQos(QosKind kind, double lease_s) {
  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  ApplyKind(q, kind, lease_s);
  // A latched topic's writer keeps its last sample per key for late joiners,
  // but its readers keep every sample until taken: with keep-last-1 readers,
  // another writer's sample on the same key arriving in the same burst (a
  // stray or hostile publisher; seen in the garbage test) replaced the
  // learner's command before it was taken, and the run stalled.
  if (kind == QosKind::kLatched) q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  // A heartbeat that shows a gap is answered with a NACK at once (Fast
  // DDS waits 5 ms).
  q.reliable_reader_qos().times.heartbeatResponseDelay = Duration_t(0.0);
  return q;
}

std::unique_ptr<EnvelopeWriter> DdsContext::Writer(const std::string& topic, QosKind kind,
                                                   uint32_t ownership_strength) {
  auto w = std::make_unique<EnvelopeWriter>();
  w->publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  w->writer_ = w->publisher_->create_datawriter(TopicFor(topic),
                                                WriterQos(kind, lease_s_, ownership_strength));
  if (!w->writer_) return nullptr;
  return w;
}

std::unique_ptr<EnvelopeReader> DdsContext::Reader(const std::string& topic, QosKind kind,
                                                   SampleHandler handler) {
  auto r = std::make_unique<EnvelopeReader>();
  r->topic_ = topic;
  r->handler_ = std::move(handler);  // before the listener can see a sample
  r->watch_liveliness_ = kind == QosKind::kLiveStream;
  r->subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  r->listener_ = std::make_unique<EnvelopeReader::Listener>(r.get());
  r->reader_ = r->subscriber_->create_datareader(TopicFor(topic), ReaderQos(kind, lease_s_),
                                                  r->listener_.get(), fdds::StatusMask::all());
  if (!r->reader_) return nullptr;
  reader_drops_.emplace_back(topic, r->drops_);
  return r;
}

std::string DdsContext::DropLine(const std::string& topic, const TopicDrops& d) {
  return fmt::format(
      "dds drops on {}: {} of another schema version, {} unparsable, {} of bad content", topic,
      d.schema_version, d.unparsable, d.bad_content);
}

std::vector<std::string> DdsContext::DropReport() const {
  std::vector<std::string> lines;
  for (const auto& [topic, d] : reader_drops_)
    lines.push_back(DropLine(topic, {d->bad_version.load(), d->bad_payload.load(),
                                     d->bad_content.load()}));
  return lines;
}

std::map<std::string, DdsContext::TopicDrops> DdsContext::DropCounts() const {
  std::map<std::string, TopicDrops> out;
  for (const auto& [topic, d] : reader_drops_)
    out[topic] += {d->bad_version.load(), d->bad_payload.load(), d->bad_content.load()};
  return out;
}

void DdsContext::AddDropsTo(RunSummary* summary) const { AddDropsTo(DropCounts(), summary); }

void DdsContext::AddDropsTo(const std::map<std::string, TopicDrops>& drops, RunSummary* summary) {
  for (const auto& [topic, d] : drops)
    summary->AddDrops(topic, d.schema_version, d.unparsable, d.bad_content);
}

}  // namespace tag::dds
