// Whether Fast DDS's data-sharing delivery makes a slot's messages cheaper
// (docs/benchmarks.md, the service's cost): the obs -> action pattern of
// dds_benchmark over a bounded, unkeyed type (bounded_envelope.idl), the
// same QoS (reliable, volatile, keep-last 4, preallocated history) with
// data sharing off (the transport of the profile carries the samples) or on
// (the readers take them from the writer's pool in shared memory; the
// transport carries discovery and acknowledgements only).
// Args {payload bytes, echo processes, pause between rounds in us, data sharing}:
//   build/tests/dds_datasharing_benchmark [--profile deploy/qos/local.xml] [benchmark flags]
// Counters: p50_us, p90_us, p99_us of the round trip, and cpu_us: the CPU
// time of this process and the echo processes per round, from the first
// round to the last.
#include <benchmark/benchmark.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bounded_envelopePubSubTypes.h"
#include "echo_processes.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;
using Clock = std::chrono::steady_clock;
using tag::bench::BoundedEnvelope;

constexpr uint32_t kStopKey = 0xFFFFFFFFu;
std::string g_profile = TAG_SOURCE_DIR "/deploy/qos/local.xml";
int g_domain = 0;

std::string PingTopic(int k) { return "tag/bench/bounded/ping/" + std::to_string(k); }
constexpr const char* kPong = "tag/bench/bounded/pong";

// Calls `handler` on the receive thread with each sample taken.
class TakeListener : public fdds::DataReaderListener {
 public:
  explicit TakeListener(std::function<void(const BoundedEnvelope&)> handler)
      : handler_(std::move(handler)) {}
  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    while (reader->take_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK)
      if (info.valid_data) handler_(sample_);
  }

 private:
  std::function<void(const BoundedEnvelope&)> handler_;
  BoundedEnvelope sample_;
};

// One participant of the profile's, with the bounded type registered and
// the writers' and readers' QoS of one data-sharing setting.
class Endpoints {
 public:
  bool Init(int domain, const std::string& profile, bool data_sharing) {
    auto* factory = fdds::DomainParticipantFactory::get_instance();
    fdds::DomainParticipantQos qos;
    if (factory->load_XML_profiles_file(profile) != ReturnCode_t::RETCODE_OK ||
        factory->get_participant_qos_from_profile("tag_participant", qos) !=
            ReturnCode_t::RETCODE_OK) {
      std::fprintf(stderr, "cannot load the participant profile of '%s'\n", profile.c_str());
      return false;
    }
    participant_ = factory->create_participant(domain, qos);
    if (participant_ == nullptr) return false;
    type_ = fdds::TypeSupport(new tag::bench::BoundedEnvelopePubSubType());
    if (type_.register_type(participant_) != ReturnCode_t::RETCODE_OK) return false;
    publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    data_sharing_ = data_sharing;
    return publisher_ != nullptr && subscriber_ != nullptr;
  }
  ~Endpoints() {
    if (participant_ == nullptr) return;
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  fdds::DataWriter* Writer(const std::string& name) {
    fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
    Common(q);
    return publisher_->create_datawriter(Topic(name), q);
  }
  fdds::DataReader* Reader(const std::string& name, fdds::DataReaderListener* listener) {
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    Common(q);
    return subscriber_->create_datareader(Topic(name), q, listener);
  }

 private:
  template <typename Qos>
  void Common(Qos& q) {
    q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 4;
    q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_MEMORY_MODE;
    if (data_sharing_)
      q.data_sharing().on("/dev/shm");
    else
      q.data_sharing().off();
  }
  fdds::Topic* Topic(const std::string& name) {
    if (fdds::Topic* t = participant_->find_topic(name, {0, 0})) return t;
    return participant_->create_topic(name, type_.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  }
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  fdds::TypeSupport type_;
  bool data_sharing_ = false;
};

// Echo process k: answers each ping with its payload until told to stop.
int RunEcho(int domain, const std::string& profile, int k, bool data_sharing) {
  sched_param param{};
  if (sched_setscheduler(0, SCHED_BATCH, &param) != 0) std::perror("echo: SCHED_BATCH");
  Endpoints dds;
  if (!dds.Init(domain, profile, data_sharing)) return 1;
  fdds::DataWriter* pong = dds.Writer(kPong);
  std::atomic<bool> stop{false};
  BoundedEnvelope answer;
  TakeListener listener([&](const BoundedEnvelope& ping) {
    if (ping.key() == kStopKey) {
      stop = true;
      return;
    }
    answer.key(static_cast<uint32_t>(k));
    answer.seq(ping.seq());
    answer.payload(ping.payload());
    pong->write(&answer);
  });
  fdds::DataReader* reader = dds.Reader(PingTopic(k), &listener);
  if (pong == nullptr || reader == nullptr) {
    std::fprintf(stderr, "echo %d: cannot create its %s\n", k,
                 pong == nullptr ? "writer" : "reader");
    return 1;
  }
  const auto give_up = Clock::now() + std::chrono::minutes(10);
  while (!stop && Clock::now() < give_up) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return 0;
}

void BM_BoundedRoundTrip(benchmark::State& state) {
  const size_t payload_bytes = static_cast<size_t>(state.range(0));
  const int echoes = static_cast<int>(state.range(1));
  const auto pause = std::chrono::microseconds(state.range(2));
  const bool data_sharing = state.range(3) != 0;
  std::vector<std::vector<std::string>> echo_args;
  for (int k = 0; k < echoes; ++k)
    echo_args.push_back({"--echo", std::to_string(g_domain), g_profile, std::to_string(k),
                         data_sharing ? "1" : "0"});
  std::vector<pid_t> pids;
  if (std::string error; !tag::bench::SpawnSelf(echo_args, &pids, &error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  {
    Endpoints dds;
    if (!dds.Init(g_domain, g_profile, data_sharing)) {
      state.SkipWithError("cannot create the participant");
      tag::bench::StopAll(pids);
      return;
    }
    std::mutex mu;
    std::condition_variable answered;
    int got = 0;
    TakeListener listener([&](const BoundedEnvelope&) {
      std::lock_guard<std::mutex> lock(mu);
      ++got;
      answered.notify_one();
    });
    std::vector<fdds::DataWriter*> pings;
    for (int k = 0; k < echoes; ++k) pings.push_back(dds.Writer(PingTopic(k)));
    fdds::DataReader* pong = dds.Reader(kPong, &listener);
    if (pong == nullptr || std::find(pings.begin(), pings.end(), nullptr) != pings.end()) {
      state.SkipWithError("cannot create the writers and the reader");
      tag::bench::StopAll(pids);
      return;
    }
    auto matched = [&] {
      fdds::SubscriptionMatchedStatus sub;
      pong->get_subscription_matched_status(sub);
      if (sub.current_count < echoes) return false;
      for (fdds::DataWriter* w : pings) {
        fdds::PublicationMatchedStatus pub;
        w->get_publication_matched_status(pub);
        if (pub.current_count < 1) return false;
      }
      return true;
    };
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while (!matched() && Clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (!matched()) {
      state.SkipWithError("the echo processes did not match in 20 s");
      tag::bench::StopAll(pids);
      return;
    }
    BoundedEnvelope ping;
    ping.key(1);
    ping.payload(std::vector<uint8_t>(payload_bytes, 'x'));
    std::vector<double> rtt_us;
    bool lost = false;
    const double cpu_before_s = tag::bench::CpuSeconds(pids);
    for (auto _ : state) {
      const auto t0 = Clock::now();
      {
        std::lock_guard<std::mutex> lock(mu);
        got = 0;
      }
      ping.seq(static_cast<uint64_t>(rtt_us.size()));
      for (fdds::DataWriter* w : pings) w->write(&ping);
      std::unique_lock<std::mutex> lock(mu);
      if (!answered.wait_for(lock, std::chrono::seconds(2), [&] { return got >= echoes; })) {
        lost = true;
        break;
      }
      lock.unlock();
      rtt_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      std::this_thread::sleep_for(pause);
    }
    tag::bench::SetRoundTripCounters(state, rtt_us, tag::bench::CpuSeconds(pids) - cpu_before_s);
    ping.key(kStopKey);
    for (fdds::DataWriter* w : pings) w->write(&ping);
    if (lost) state.SkipWithError("an answer missing after 2 s (not matched?)");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  tag::bench::StopAll(pids);
}
// {payload bytes, echo processes, pause between rounds in us, data sharing}
BENCHMARK(BM_BoundedRoundTrip)
    ->Args({2600, 1, 500, 0})
    ->Args({2600, 1, 500, 1})
    ->Args({2600, 4, 2000, 0})
    ->Args({2600, 4, 2000, 1})
    ->Iterations(5000)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  if (argc == 6 && std::strcmp(argv[1], "--echo") == 0)
    return RunEcho(std::atoi(argv[2]), argv[3], std::atoi(argv[4]), std::atoi(argv[5]) != 0);
  return tag::bench::RunBenchmarks("dds_datasharing_benchmark", argc, argv, &g_profile, &g_domain);
}
