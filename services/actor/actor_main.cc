// actor: one UAV agent's policy service.  Stops on SIGINT/SIGTERM.
//   actor --agent K [--agents 4] [--domain D] [--profile deploy/qos/local.xml]
//         [--scheduling batch|normal] [--cpu N]
#include <CLI/CLI.hpp>
#include <sched.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstring>

#include "common/signals.h"
#include "services/actor/actor_node.h"

int main(int argc, char** argv) {
  CLI::App app{"actor: a UAV agent's policy over DDS"};
  tag::actor::ActorOptions opt;
  app.add_option("--agent", opt.agent, "UAV index (0-based)")->required();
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
  CLI11_PARSE(app, argc, argv);
  // Like the policy below, before any thread exists.  On this project's
  // 2-vCPU VM the kernel left actors queued behind envsim on one CPU for
  // about 100 ms after every update (it shows no cache topology; wake-ups
  // seemed not to look for the idle CPU); spread by hand, the round trip's
  // p50 fell by about a sixth (README, issue 4).
  if (cpu >= 0) {
    cpu_set_t allowed;
    CPU_ZERO(&allowed);
    if (sched_getaffinity(0, sizeof(allowed), &allowed) != 0 || !CPU_ISSET(cpu, &allowed)) {
      spdlog::error("actor {}: --cpu {} is not a CPU this process may run on", opt.agent, cpu);
      return EXIT_FAILURE;
    }
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpu, &one);
    if (sched_setaffinity(0, sizeof(one), &one) != 0) {
      spdlog::error("actor {}: cannot run on CPU {} only ({})", opt.agent, cpu,
                    std::strerror(errno));
      return EXIT_FAILURE;
    }
  }
  // Before any thread exists, so that every DDS thread inherits it.  Where
  // actors share cores with envsim (the local deployment), a woken actor
  // that preempts envsim delays the other agents' observations: with
  // SCHED_BATCH envsim writes all K first (README, issue 4: the round trip's
  // p50 fell by about a fifth).  Any user may choose SCHED_BATCH.
  if (scheduling == "batch") {
    sched_param param{};
    param.sched_priority = 0;
    if (sched_setscheduler(0, SCHED_BATCH, &param) != 0)
      spdlog::warn("actor {}: cannot use SCHED_BATCH ({}); runs with the normal policy", opt.agent,
                   std::strerror(errno));
  }
  spdlog::flush_on(spdlog::level::info);  // logs are read live (launcher, tests)
  tag::actor::ActorNode node;
  if (tag::Status s = node.Configure(opt); !s.ok()) {
    spdlog::error("actor: {}", s.message());
    return EXIT_FAILURE;
  }
  tag::StopOnSignals(&node);
  node.Run();
  const tag::actor::ActorCounters c = node.counters();
  spdlog::info("actor {}: stopped after {} answers ({} policies adopted, {} refused); "
               "observation -> actions written p50 {:.0f} us, p99 {:.0f} us",
               opt.agent, c.answered, c.policies_adopted, c.policies_refused,
               c.AnswerQuantileUs(0.5), c.AnswerQuantileUs(0.99));
  return EXIT_SUCCESS;
}
