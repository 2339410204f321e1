// actor: one UAV agent's policy service (or several: --agents-range, one DDS
// participant with an action writer and a liveliness writer per UAV, so killing
// the process fails exactly its UAVs).  Stops on SIGINT/SIGTERM.
//   actor --agent K | --agents-range A-B  [--agents 4] [--domain D]
//         [--profile deploy/qos/local.xml] [--scheduling batch|normal] [--cpu N]
//         [--summary FILE]
#include <CLI/CLI.hpp>
#include <sched.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <memory>
#include <sstream>
#include <thread>
#include <vector>

#include "common/run_summary.h"
#include "common/signals.h"
#include "services/actor/actor_node.h"

namespace {

struct StopFlag {
  std::atomic<bool> stop{false};
  void Stop() { stop = true; }  // async-signal-safe: the loop polls it every 20 ms
};

void LogCounters(int agent, const tag::actor::ActorCounters& c, double lease_ms) {
  spdlog::info("actor {}: stopped after {} answers ({} policies adopted, {} refused); "
               "observation -> actions written p50 {:.0f} us, p99 {:.0f} us; longest time "
               "without a liveliness assertion {:.0f} ms (lease {:.0f} ms)",
               agent, c.answered, c.policies_adopted, c.policies_refused,
               c.AnswerQuantileUs(0.5), c.AnswerQuantileUs(0.99), c.max_liveliness_gap_ms,
               lease_ms);
}

// On this project's 2-vCPU VM the kernel left actors queued behind envsim
// on one CPU for about 100 ms after every update (it shows no cache
// topology; wake-ups seemed not to look for the idle CPU); spread by hand,
// the round trip's p50 fell by about a sixth (docs/benchmarks.md).
bool PinToCpu(int agent, int cpu) {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof(allowed), &allowed) != 0 || !CPU_ISSET(cpu, &allowed)) {
    spdlog::error("actor {}: --cpu {} is not a CPU this process may run on", agent, cpu);
    return false;
  }
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpu, &one);
  if (sched_setaffinity(0, sizeof(one), &one) != 0) {
    spdlog::error("actor {}: cannot run on CPU {} only ({})", agent, cpu, std::strerror(errno));
    return false;
  }
  return true;
}

// Where actors share cores with envsim (the local deployment), a woken actor
// that preempts envsim delays the other agents' observations: with
// SCHED_BATCH envsim writes all K first (the round trip's p50 fell by about
// a fifth, docs/benchmarks.md).  Any user may choose SCHED_BATCH.
void UseBatchScheduling(int agent) {
  sched_param param{};
  param.sched_priority = 0;
  if (sched_setscheduler(0, SCHED_BATCH, &param) != 0)
    spdlog::warn("actor {}: cannot use SCHED_BATCH ({}); runs with the normal policy", agent,
                 std::strerror(errno));
}

// UAVs first..last (one, or --agents-range) on the one participant of this
// process, each with its own node and liveliness-asserting writer, until
// SIGINT/SIGTERM; then the counters in the log and in `summary_path`.
int Serve(const tag::actor::ActorOptions& base, int first, int last,
          const std::string& summary_path) {
  const std::string who = first == last ? "actor " + std::to_string(first)
                                        : "actors " + std::to_string(first) + "-" +
                                              std::to_string(last);
  StopFlag flag;             // outlives the context's freeze watch, which may set it
  tag::dds::DdsContext dds;  // outlives the nodes (declared first)
  const std::string participant =
      first == last ? "tag-actor-" + std::to_string(first)
                    : "tag-actors-" + std::to_string(first) + "-" + std::to_string(last);
  if (tag::Status s = dds.Init(base.domain, base.profile_file, participant,
                               base.liveliness_lease_s);
      !s.ok()) {
    spdlog::error("{}: {}", who, s.message());
    return EXIT_FAILURE;
  }
  std::vector<std::unique_ptr<tag::actor::ActorNode>> nodes;
  for (int k = first; k <= last; ++k) {
    tag::actor::ActorOptions o = base;
    o.agent = k;
    nodes.push_back(std::make_unique<tag::actor::ActorNode>());
    if (tag::Status s = nodes.back()->Configure(o, &dds); !s.ok()) {
      spdlog::error("actor {}: {}", k, s.message());
      return EXIT_FAILURE;
    }
  }
  spdlog::info("{}: serving", who);
  tag::StopOnSignals(&flag);
  dds.WatchForFreezes([&flag] { flag.Stop(); });
  while (!flag.stop) {
    for (auto& n : nodes) n->Tick();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  tag::RunSummary summary("actor");
  summary["agents"] = nlohmann::json::array();
  for (size_t i = 0; i < nodes.size(); ++i) {
    const int k = first + static_cast<int>(i);
    const tag::actor::ActorCounters c = nodes[i]->counters();
    LogCounters(k, c, 1000 * base.liveliness_lease_s);
    summary["agents"].push_back({{"agent", k},
                                 {"answered", c.answered},
                                 {"policies_adopted", c.policies_adopted},
                                 {"policies_refused", c.policies_refused},
                                 {"bad_observations", c.bad_observations},
                                 {"answer_us", {{"p50", c.AnswerQuantileUs(0.5)},
                                                {"p99", c.AnswerQuantileUs(0.99)}}},
                                 {"longest_liveliness_gap_ms", c.max_liveliness_gap_ms},
                                 {"lease_ms", 1000 * base.liveliness_lease_s}});
  }
  nodes.clear();  // their readers go before the participant
  for (const std::string& line : dds.DropReport()) spdlog::info("{}: {}", who, line);
  dds.AddDropsTo(&summary);
  if (tag::Status s = summary.Write(summary_path); !s.ok()) {
    spdlog::error("{}: {}", who, s.message());
    return EXIT_FAILURE;
  }
  return dds.frozen() ? tag::dds::kExitFrozen : EXIT_SUCCESS;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"actor: a UAV agent's policy over DDS"};
  tag::actor::ActorOptions opt;
  auto* one = app.add_option("--agent", opt.agent, "UAV index (0-based)");
  std::string range;
  auto* many = app.add_option("--agents-range", range,
                              "serve UAVs A to B (inclusive, 0-based) from this one process");
  one->excludes(many);
  many->excludes(one);
  app.add_option("--agents", opt.num_agents, "number of UAVs K_U")->check(CLI::Range(1, 1024));
  app.add_option("--domain", opt.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--profile", opt.profile_file, "Fast DDS XML profiles")->required();
  app.add_option("--lease", opt.liveliness_lease_s, "liveliness lease (s)")
      ->check(CLI::Range(0.05, 60.0));
  app.add_option("--seed", opt.seed, "sampling seed");
  app.add_option("--policy", opt.policy_file, "run these weights (a PolicyBlob file) from the start");
  app.add_option("--policy-arch", opt.policy_arch, "the policy architecture it runs")
      ->check(CLI::IsMember({"mlp", "attention"}));
  std::string scheduling = "batch";
  app.add_option("--scheduling", scheduling,
                 "Linux scheduling policy: batch (SCHED_BATCH: a woken actor does not preempt "
                 "the envsim still publishing the slot) or normal")
      ->check(CLI::IsMember({"batch", "normal"}));
  int cpu = -1;
  app.add_option("--cpu", cpu,
                 "run on this CPU only (default: wherever the kernel puts it); the local "
                 "deployment spreads the actors over the CPUs it may use")
      ->check(CLI::Range(0, CPU_SETSIZE - 1));
  std::string summary_path;
  app.add_option("--summary", summary_path, "write the run's counters here as JSON at exit");
  app.add_option("--deaf-after", opt.deaf_after_answers,
                 "fault injection: after N answers receive nothing more, liveliness still "
                 "asserted (a wedged transport's symptom)")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 40));
  app.add_option("--stall-after", opt.stall_after_answers,
                 "fault injection: hold the answer after N answers 2 s, once (a hung answer "
                 "path: liveliness is no longer asserted)")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 40));
  CLI11_PARSE(app, argc, argv);
  int first = opt.agent, last = opt.agent;
  if (!*one && !*many) {
    std::fprintf(stderr, "actor: give --agent K or --agents-range A-B\n");
    return EXIT_FAILURE;
  }
  if (*many) {
    char dash = 0;
    std::istringstream in(range);
    if (!(in >> first >> dash >> last) || dash != '-' || !in.eof() || first < 0 || last < first ||
        last >= opt.num_agents) {
      std::fprintf(stderr, "actor: --agents-range '%s' is not A-B with 0 <= A <= B < --agents %d\n",
                   range.c_str(), opt.num_agents);
      return EXIT_FAILURE;
    }
    opt.agent = first;
  }
  // Both before any thread exists, so that every DDS thread inherits them.
  if (cpu >= 0 && !PinToCpu(opt.agent, cpu)) return EXIT_FAILURE;
  if (scheduling == "batch") UseBatchScheduling(opt.agent);
  spdlog::flush_on(spdlog::level::info);  // logs are read live (launcher, tests)
  return Serve(opt, first, last, summary_path);
}
