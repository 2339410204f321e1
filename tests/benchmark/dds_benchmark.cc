// The floor of the obs -> action round trip: one ping-pong between two
// processes over the project's DDS helpers (tag::dds), with the payload of an
// actor's observations (E = 16: 2.6 KB).  The echo process answers on the
// receive thread, as an actor does; this one waits in Take, as envsim does.
//   build/tests/dds_benchmark [--profile deploy/qos/local_shm.xml] [benchmark flags]
// Counters: p50_us and p99_us of the round trip (real time).
#include <benchmark/benchmark.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "common/dds/dds.h"
#include "common/quantile.h"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;
constexpr const char* kPing = "tag/bench/ping";
constexpr const char* kPong = "tag/bench/pong";
constexpr uint32_t kStopKey = 0xFFFFFFFFu;

std::string g_profile = TAG_SOURCE_DIR "/deploy/qos/local_shm.xml";
int g_domain = 0;

// The echo process: answers every ping with its payload until told to stop.
int RunEcho(int domain, const std::string& profile) {
  tag::dds::DdsContext dds;
  if (tag::Status s = dds.Init(domain, profile, "tag-bench-echo"); !s.ok()) {
    std::fprintf(stderr, "echo: %s\n", s.message().c_str());
    return 1;
  }
  auto pong = dds.Writer(kPong, tag::dds::QosKind::kStream);
  std::atomic<bool> stop{false};
  auto ping = dds.Reader(kPing, tag::dds::QosKind::kStream,
                         [&](tag::dds::EnvelopeReader&, tag::dds::Sample s) {
                           if (s.key == kStopKey) stop = true;
                           else pong->WriteRaw(s.key, s.schema_version, s.payload);
                         });
  const auto give_up = Clock::now() + std::chrono::minutes(10);
  while (!stop && Clock::now() < give_up) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return 0;
}

void BM_DdsRoundTrip(benchmark::State& state) {
  const size_t payload_bytes = static_cast<size_t>(state.range(0));
  const std::string domain = std::to_string(g_domain);
  char self[4096] = {0};
  if (readlink("/proc/self/exe", self, sizeof(self) - 1) < 0) {
    state.SkipWithError("cannot find /proc/self/exe");
    return;
  }
  std::vector<std::string> args = {self, "--echo", domain, g_profile};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t echo = 0;
  if (posix_spawn(&echo, self, nullptr, nullptr, argv.data(), environ) != 0) {
    state.SkipWithError("cannot start the echo process");
    return;
  }
  {
    tag::dds::DdsContext dds;
    if (tag::Status s = dds.Init(g_domain, g_profile, "tag-bench-client"); !s.ok()) {
      state.SkipWithError(s.message().c_str());
      kill(echo, SIGTERM);
      waitpid(echo, nullptr, 0);
      return;
    }
    auto ping = dds.Writer(kPing, tag::dds::QosKind::kStream);
    auto pong = dds.Reader(kPong, tag::dds::QosKind::kStream);
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while ((ping->Matched() < 1 || pong->Matched() < 1) && Clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const std::string payload(payload_bytes, 'x');
    std::vector<double> rtt_us;
    bool lost = false;
    for (auto _ : state) {
      const auto t0 = Clock::now();
      ping->WriteRaw(1, tag::dds::kSchemaVersion, payload);
      if (!pong->Take(std::chrono::seconds(2))) {
        lost = true;
        break;
      }
      rtt_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      // Paced as a slot is (the envsim steps between round trips), so each
      // ping finds the echo process asleep.
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    ping->WriteRaw(kStopKey, tag::dds::kSchemaVersion, "");
    if (lost) state.SkipWithError("no answer within 2 s (not matched?)");
    if (!rtt_us.empty()) {
      state.counters["p50_us"] = tag::Quantile(rtt_us, 0.5);
      state.counters["p99_us"] = tag::Quantile(rtt_us, 0.99);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  kill(echo, SIGTERM);
  waitpid(echo, nullptr, 0);
}
BENCHMARK(BM_DdsRoundTrip)->Arg(2600)->Iterations(5000)->UseRealTime()->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  if (argc == 4 && std::strcmp(argv[1], "--echo") == 0) return RunEcho(std::atoi(argv[2]), argv[3]);
  benchmark::Initialize(&argc, argv);
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--profile") == 0 && i + 1 < argc) {
      g_profile = argv[++i];
    } else {
      std::fprintf(stderr, "dds_benchmark: unknown argument '%s'\n", argv[i]);
      return 2;
    }
  }
  g_domain = 150 + getpid() % 80;  // a domain of its own, as the tests use
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
