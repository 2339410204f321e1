// The floor of the obs -> action round trip, over the project's DDS helpers
// (tag::dds) and nothing else: no simulation, no learner, no inference.
// Args {payload bytes per agent, agents, echo processes, pause us, mode, live}:
//   * /2600/1/1/500/0/0: one ping-pong between two processes, with the
//     payload of an actor's observations (E = 16: 2.6 KB).
//   * /2600/4/4/2000/0/0: a slot's pattern: one message to each of 4 echo
//     processes (the actors), 4 answers back, and 2 ms between rounds
//     (envsim's step), so every echo process is asleep when its ping comes.
//   * /2600/4/4/2000/1/0: the same with one message of all four observations
//     that every echo process reads (one observation message per slot).
//   * /2600/4/1/2000/0/0: one echo process for the four agents
//     (run_local.py --actors-per-process 4): a message per agent each way.
//   * /2600/4/1/2000/2/0: the same batched: one message of the four agents'
//     observations to the process, one answer of all four back.
//   * /2600/4/4/2000/0/1: the slot's pattern with live = 1, the answers
//     going as the actors' actions do, on a writer with MANUAL_BY_TOPIC
//     liveliness (QosKind::kLiveStream: each write asserts it, the reader
//     re-arms its lease); live = 0: plain kStream.
// The echo processes answer on the receive thread with SCHED_BATCH, as the
// actors do; this one waits in TakeAtLeast, as envsim does.
//   build/tests/dds_benchmark [--profile deploy/qos/local_shm.xml] [benchmark flags]
// Counters: p50_us, p90_us and p99_us of the round trip (real time), and
// cpu_us: the CPU time (user + system) of this process and the echo
// processes together per round, from the first round to the last (the
// start-up and discovery left out): on two cores the messages' CPU, not
// the wait, is what a slot pays.
#include <benchmark/benchmark.h>
#include <sched.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "common/dds/dds.h"
#include "echo_processes.h"

namespace {

using Clock = std::chrono::steady_clock;
constexpr const char* kPong = "tag/bench/pong";
// k < 0: the one ping topic every echo process reads.
std::string PingTopic(int k) {
  return k < 0 ? "tag/bench/ping/all" : "tag/bench/ping/" + std::to_string(k);
}
constexpr uint32_t kStopKey = 0xFFFFFFFFu;

std::string g_profile = TAG_SOURCE_DIR "/deploy/qos/local_shm.xml";
int g_domain = 0;

enum class Mode { kPerAgent = 0, kSharedPing = 1, kBatched = 2 };

// Echo process serving agents [first, first + count): answers every ping on
// their topics with the payload, keyed by the agent (batched: one answer of
// all its agents, keyed by the first), until told to stop.
int RunEcho(int domain, const std::string& profile, int first, int count, Mode mode, bool live) {
  // As the actors run by default (services/actor: --scheduling batch).
  sched_param param{};
  if (sched_setscheduler(0, SCHED_BATCH, &param) != 0) std::perror("echo: SCHED_BATCH");
  tag::dds::DdsContext dds;
  if (tag::Status s = dds.Init(domain, profile, "tag-bench-echo-" + std::to_string(first));
      !s.ok()) {
    std::fprintf(stderr, "echo %d: %s\n", first, s.message().c_str());
    return 1;
  }
  auto pong = dds.Writer(kPong, live ? tag::dds::QosKind::kLiveStream : tag::dds::QosKind::kStream);
  std::atomic<bool> stop{false};
  std::vector<std::unique_ptr<tag::dds::EnvelopeReader>> pings;
  auto reader = [&](int topic_agent, int answer_key) {
    return dds.Reader(PingTopic(topic_agent), tag::dds::QosKind::kStream,
                      [&, answer_key](tag::dds::EnvelopeReader&, tag::dds::Sample s) {
                        if (s.key == kStopKey)
                          stop = true;
                        else
                          pong->WriteRaw(static_cast<uint32_t>(answer_key), s.schema_version,
                                         s.payload);
                      });
  };
  if (mode == Mode::kSharedPing)
    pings.push_back(reader(-1, first));
  else if (mode == Mode::kBatched)
    pings.push_back(reader(first, first));
  else
    for (int k = first; k < first + count; ++k) pings.push_back(reader(k, k));
  const auto give_up = Clock::now() + std::chrono::minutes(10);
  while (!stop && Clock::now() < give_up) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return 0;
}

void BM_DdsRoundTrip(benchmark::State& state) {
  const size_t bytes_per_agent = static_cast<size_t>(state.range(0));
  const int agents = static_cast<int>(state.range(1));
  const int processes = static_cast<int>(state.range(2));
  const auto pause = std::chrono::microseconds(state.range(3));
  const Mode mode = static_cast<Mode>(state.range(4));
  const bool live = state.range(5) != 0;
  if (processes < 1 || agents % processes != 0) {
    state.SkipWithError("the agents must split evenly over the echo processes");
    return;
  }
  const int per_process = agents / processes;
  // The pings written each round (topic agent, payload agents) and the answers expected.
  std::vector<std::pair<int, int>> pings_of_round;
  int answers = agents;
  if (mode == Mode::kSharedPing) {
    pings_of_round = {{-1, agents}};
    answers = processes;
  } else if (mode == Mode::kBatched) {
    for (int p = 0; p < processes; ++p) pings_of_round.push_back({p * per_process, per_process});
    answers = processes;
  } else {
    for (int k = 0; k < agents; ++k) pings_of_round.push_back({k, 1});
  }
  std::vector<std::vector<std::string>> echo_args;
  for (int p = 0; p < processes; ++p)
    echo_args.push_back({"--echo", std::to_string(g_domain), g_profile,
                         std::to_string(p * per_process), std::to_string(per_process),
                         std::to_string(static_cast<int>(mode)), live ? "1" : "0"});
  std::vector<pid_t> pids;
  if (std::string error; !tag::bench::SpawnSelf(echo_args, &pids, &error)) {
    state.SkipWithError(error.c_str());
    return;
  }
  {
    tag::dds::DdsContext dds;
    if (tag::Status s = dds.Init(g_domain, g_profile, "tag-bench-client"); !s.ok()) {
      state.SkipWithError(s.message().c_str());
      tag::bench::StopAll(pids);
      return;
    }
    std::vector<std::unique_ptr<tag::dds::EnvelopeWriter>> pings;
    std::vector<std::string> payloads;
    for (const auto& [topic_agent, payload_agents] : pings_of_round) {
      pings.push_back(dds.Writer(PingTopic(topic_agent), tag::dds::QosKind::kStream));
      payloads.emplace_back(bytes_per_agent * static_cast<size_t>(payload_agents), 'x');
    }
    const int readers_per_ping = mode == Mode::kSharedPing ? processes : 1;
    auto pong =
        dds.Reader(kPong, live ? tag::dds::QosKind::kLiveStream : tag::dds::QosKind::kStream);
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    auto matched = [&] {
      if (pong->Matched() < processes) return false;
      for (auto& w : pings)
        if (w->Matched() < readers_per_ping) return false;
      return true;
    };
    while (!matched() && Clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::vector<double> rtt_us;
    bool lost = false;
    const double cpu_before_s =
        tag::bench::CpuSeconds(pids);  // after the start-up and the matching
    for (auto _ : state) {
      const auto t0 = Clock::now();
      for (size_t i = 0; i < pings.size(); ++i)
        pings[i]->WriteRaw(1, tag::dds::kSchemaVersion, payloads[i]);
      size_t got = 0;
      const auto give_up = t0 + std::chrono::seconds(2);
      while (got < static_cast<size_t>(answers) && Clock::now() < give_up)
        got += pong->TakeAtLeast(answers - got, give_up - Clock::now()).size();
      if (got < static_cast<size_t>(answers)) {
        lost = true;
        break;
      }
      rtt_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      std::this_thread::sleep_for(pause);
    }
    tag::bench::SetRoundTripCounters(state, rtt_us, tag::bench::CpuSeconds(pids) - cpu_before_s);
    for (auto& w : pings) w->WriteRaw(kStopKey, tag::dds::kSchemaVersion, "");
    if (lost) state.SkipWithError("an answer missing after 2 s (not matched?)");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  tag::bench::StopAll(pids);
}
// {payload bytes per agent, agents, echo processes, pause between rounds in us, mode, live}
BENCHMARK(BM_DdsRoundTrip)
    ->Args({2600, 1, 1, 500, 0, 0})
    ->Args({2600, 4, 4, 2000, 0, 0})
    ->Args({2600, 4, 4, 2000, 0, 1})
    ->Args({2600, 4, 4, 2000, 1, 0})
    ->Args({2600, 4, 1, 2000, 0, 0})
    ->Args({2600, 4, 1, 2000, 2, 0})
    ->Iterations(5000)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  if (argc == 8 && std::strcmp(argv[1], "--echo") == 0)
    return RunEcho(std::atoi(argv[2]), argv[3], std::atoi(argv[4]), std::atoi(argv[5]),
                   static_cast<Mode>(std::atoi(argv[6])), std::atoi(argv[7]) != 0);
  return tag::bench::RunBenchmarks("dds_benchmark", argc, argv, &g_profile, &g_domain);
}
