// actor: one UAV agent's policy service.  Stops on SIGINT/SIGTERM.
//   actor --agent K [--agents 4] [--domain D] [--profile deploy/qos/local.xml]
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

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
  CLI11_PARSE(app, argc, argv);
  spdlog::flush_on(spdlog::level::info);  // logs are read live (launcher, tests)
  tag::actor::ActorNode node;
  if (tag::Status s = node.Configure(opt); !s.ok()) {
    spdlog::error("actor: {}", s.message());
    return EXIT_FAILURE;
  }
  tag::StopOnSignals(&node);
  node.Run();
  spdlog::info("actor {}: stopped after {} answers ({} policies adopted, {} refused)", opt.agent,
               node.counters().answered, node.counters().policies_adopted,
               node.counters().policies_refused);
  return EXIT_SUCCESS;
}
