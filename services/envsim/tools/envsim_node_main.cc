// envsim_node: the simulator as a DDS service.  Stops on SIGINT/SIGTERM or
// when the learner says SHUTDOWN.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <fstream>

#include "common/run_summary.h"
#include "common/signals.h"
#include "services/envsim/node/envsim_node.h"

namespace {

// At exit, whatever the outcome: the counters in the log and in
// summary.json, and every round trip for a benchmark to pool.
void Report(const tag::envsim::EnvSimNode& node, const tag::envsim::EnvSimOptions& opt,
            const std::string& summary_path, const std::string& round_trip_log) {
  const auto& c = node.counters();
  spdlog::info("envsim {}: {} slots, {} missed actions, {} stale, {} bad, {} liveliness failures, "
               "{} never heard, {} re-sent observation rounds; obs->action round trip p50 {:.0f} us, p99 {:.0f} us",
               opt.envsim_id, c.slots, c.missed_actions, c.stale_actions, c.bad_actions,
               c.liveliness_failures, c.never_heard_failures, c.resent_observations,
               c.RoundTripQuantileUs(0.5),
               c.RoundTripQuantileUs(0.99));
  for (const std::string& line : node.DropReport())
    spdlog::info("envsim {}: {}", opt.envsim_id, line);
  tag::RunSummary summary("envsim");
  summary["envsim_id"] = opt.envsim_id;
  summary["slots"] = c.slots;
  summary["missed_actions"] = c.missed_actions;
  summary["stale_actions"] = c.stale_actions;
  summary["bad_actions"] = c.bad_actions;
  summary["liveliness_failures"] = c.liveliness_failures;  // actor deaths seen
  summary["never_heard_failures"] = c.never_heard_failures;  // no actor known at a deadline
  summary["resent_observation_rounds"] = c.resent_observations;
  summary["unsent_observations"] = c.unsent_observations;
  summary["faults_announced"] = c.faults_announced;
  summary["restarts_announced"] = c.restarts_announced;
  summary["restarts_served"] = c.restarts_served;
  summary["wedged_actors"] = c.wedged_actors;
  summary["wedged_healed"] = c.wedged_healed;
  summary["round_trip_us"] = {{"count", c.round_trip_us.size()},
                              {"p50", c.RoundTripQuantileUs(0.5)},
                              {"p99", c.RoundTripQuantileUs(0.99)}};
  node.AddDropsTo(&summary);
  if (tag::Status w = summary.Write(summary_path); !w.ok()) spdlog::error("envsim_node: {}", w.message());
  if (!round_trip_log.empty()) {
    std::ofstream out(round_trip_log);
    for (double us : c.round_trip_us) out << static_cast<long long>(us) << '\n';
    if (!out) spdlog::error("envsim_node: cannot write the round trips to '{}'", round_trip_log);
  }
}

// The scenario and the scripted faults, read into `opt`.
tag::Status LoadOptions(const std::string& config_path, const std::vector<std::string>& overrides,
                        const std::string& scenario, const std::vector<std::string>& faults,
                        tag::envsim::EnvSimOptions* opt) {
  auto sim = tag::envsim::LoadSimConfig(config_path, overrides, scenario);
  if (!sim.ok()) return sim.status();
  opt->sim = *sim;
  for (const auto& f : faults) {
    auto spec = tag::envsim::ParseFaultSpec(f);
    if (!spec.ok()) return spec.status();
    opt->faults.push_back(*spec);
  }
  return tag::Status::Ok();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"envsim_node: E environments in lockstep over DDS"};
  tag::envsim::EnvSimOptions opt;
  std::string scenario, config_path;
  std::vector<std::string> overrides, faults;
  app.add_option("--id", opt.envsim_id, "envsim id (0..N-1)")->check(CLI::Range(0, 1023));
  app.add_option("--envs", opt.num_envs, "environments")->check(CLI::Range(1, 4096));
  app.add_option("--seed", opt.seed, "run seed");
  app.add_option("--scenario", scenario, "urban, suburban or rural")
      ->check(CLI::IsMember(tag::envsim::ScenarioNames()));
  app.add_option("--config", config_path, "simulator YAML config");
  app.add_option("--set", overrides, "simulator override key=value (repeatable)");
  app.add_option("--domain", opt.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--profile", opt.profile_file, "Fast DDS XML profiles")->required();
  app.add_option("--lease", opt.liveliness_lease_s, "actor liveliness lease (s)")
      ->check(CLI::Range(0.05, 60.0));
  // 0: every live actor misses every slot after the first (tests the late path).
  app.add_option("--action-timeout", opt.action_timeout_s, "per-slot action deadline (s)")
      ->check(CLI::Range(0.0, 600.0));
  app.add_option("--wedged-after-slots", opt.wedged_after_slots,
                 "ask for an actor's replacement after this many slots in a row unanswered "
                 "with its liveliness asserted (a wedged transport; 0: never)")
      ->check(CLI::Range(0, 1000000));
  std::string summary_path;
  app.add_option("--summary", summary_path, "write the run's counters here as JSON at exit");
  std::string round_trip_log;
  app.add_option("--round-trip-log", round_trip_log,
                 "at exit, write every complete slot's obs->action round trip (us), one a line");
  app.add_option("--fault", faults, "print FAULT kill-actor at agent:episode:slot, and with :back_slot FAULT "
                 "restart-actor there, the UAV serving again from that slot (repeatable)");
  app.add_flag("--restart-killed-next-iteration", opt.restart_killed_next_iteration,
               "a --fault without back_slot: FAULT restart-actor at slot 0 of the next iteration, "
               "held until the new actor answers (the UAV back at the next episode, as in-process)");
  auto* evaluate = app.add_option("--evaluate", opt.evaluate.episodes,
                                  "run this many episodes without a learner, recorded in --run-dir")
                       ->check(CLI::Range(int64_t{1}, int64_t{1000000000}));
  app.add_option("--run-dir", opt.evaluate.run_dir, "evaluation: the run folder")->needs(evaluate);
  app.add_option("--method", opt.evaluate.method, "evaluation: the method column of the CSVs")
      ->needs(evaluate);
  app.add_option("--phase", opt.evaluate.phase, "evaluation: the mobility phase")
      ->check(CLI::IsMember({"standard", "merging", "evacuation"}))
      ->needs(evaluate);
  bool sample = false;
  app.add_flag("--sample", sample, "evaluation: the actors sample their policy (default: greedy)")
      ->needs(evaluate);
  CLI11_PARSE(app, argc, argv);
  opt.evaluate.greedy = !sample;
  if (opt.evaluate.episodes > 0 && opt.evaluate.run_dir.empty()) {
    std::fprintf(stderr, "envsim_node: error: --evaluate needs --run-dir\n");
    return EXIT_FAILURE;
  }
  spdlog::flush_on(spdlog::level::info);  // logs are read live (launcher, tests)
  if (tag::Status l = LoadOptions(config_path, overrides, scenario, faults, &opt); !l.ok()) {
    spdlog::error("envsim_node: {}", l.message());
    return EXIT_FAILURE;
  }
  tag::envsim::EnvSimNode node;
  if (tag::Status s = node.Configure(opt); !s.ok()) {
    spdlog::error("envsim_node: {}", s.message());
    return EXIT_FAILURE;
  }
  tag::StopOnSignals(&node);
  tag::Status s = node.Run();
  Report(node, opt, summary_path, round_trip_log);
  if (!s.ok()) {
    spdlog::error("envsim_node: {}", s.message());
    return EXIT_FAILURE;
  }
  return node.frozen() ? tag::dds::kExitFrozen : EXIT_SUCCESS;
}
