// monitor: the live view of a running system (Foxglove WebSocket protocol and
// a page of its own on the same port).  Stops on SIGINT/SIGTERM.
//   monitor --domain D --profile deploy/qos/local.xml [--port 8765] [--bind 127.0.0.1]
//           [--web-dir services/monitor/web] [--allow-faults]
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>

#include "common/signals.h"
#include "services/monitor/monitor_node.h"

#ifndef TAG_MONITOR_WEB_DIR
#define TAG_MONITOR_WEB_DIR ""
#endif

int main(int argc, char** argv) {
  CLI::App app{"monitor: the live view of the fleet (Foxglove WebSocket protocol and a page)"};
  tag::monitor::MonitorOptions opt;
  opt.server.web_dir = TAG_MONITOR_WEB_DIR;
  app.add_option("--domain", opt.domain, "DDS domain id")->check(CLI::Range(0, 232));
  std::string summary_path;
  app.add_option("--summary", summary_path, "write the run's counters here as JSON at exit");
  app.add_option("--profile", opt.profile_file, "Fast DDS XML profiles")->required();
  app.add_option("--port", opt.server.port, "TCP port (0: any free one, printed)")
      ->check(CLI::Range(0, 65535));
  app.add_option("--bind", opt.server.bind, "address to listen on (default loopback only)");
  app.add_option("--web-dir", opt.server.web_dir, "the page's files")->check(CLI::ExistingDirectory);
  app.add_option("--max-rate", opt.max_rate_hz, "frames forwarded per second at most (default 5)")
      ->check(CLI::Range(0.1, 1000.0));
  bool allow_faults = false;
  app.add_flag("--allow-faults", allow_faults,
               "the page may kill or restart an actor: printed as 'FAULT kill-actor K' / "
               "'FAULT restart-actor K' for the launcher, which owns the processes");
  CLI11_PARSE(app, argc, argv);
  spdlog::flush_on(spdlog::level::info);
  opt.server.metadata["allow_faults"] = allow_faults ? "true" : "false";
  if (allow_faults)
    opt.server.on_fault = [](const std::string& action, int agent) {
      std::printf("FAULT %s-actor %d\n", action.c_str(), agent);
      std::fflush(stdout);
    };
  tag::monitor::MonitorNode node;
  if (tag::Status s = node.Configure(opt); !s.ok()) {
    spdlog::error("monitor: {}", s.message());
    return EXIT_FAILURE;
  }
  // The launcher and tests read the address from this line.
  std::printf("MONITOR listening on http://%s:%u/\n", opt.server.bind.c_str(), node.port());
  std::fflush(stdout);
  tag::StopOnSignals(&node);
  node.Run();
  const auto& c = node.counters();
  const auto& s = node.server_counters();
  spdlog::info("monitor: stopped; {} frames received, {} forwarded, {} rate-limited; {} clients, "
               "{} closed for bad input, {} frames sent, {} superseded; {} DDS rejoin(s)",
               c.frames_received.load(), c.frames_forwarded.load(),
               c.frames_rate_limited.load(), s.clients_accepted.load(),
               s.clients_closed_bad_input.load(), s.frames_sent.load(),
               s.frames_superseded.load(), c.dds_rejoins.load());
  for (const std::string& line : node.DropReport()) spdlog::info("monitor: {}", line);
  tag::RunSummary summary("monitor");
  summary["frames_received"] = c.frames_received.load();
  summary["frames_forwarded"] = c.frames_forwarded.load();
  summary["frames_rate_limited"] = c.frames_rate_limited.load();
  summary["clients_accepted"] = s.clients_accepted.load();
  summary["clients_closed_bad_input"] = s.clients_closed_bad_input.load();
  summary["frames_sent"] = s.frames_sent.load();
  summary["frames_superseded"] = s.frames_superseded.load();
  summary["dds_rejoins"] = c.dds_rejoins.load();
  node.AddDropsTo(&summary);
  if (tag::Status w = summary.Write(summary_path); !w.ok()) {
    spdlog::error("monitor: {}", w.message());
    return EXIT_FAILURE;
  }
  return EXIT_SUCCESS;
}
