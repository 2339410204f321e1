// envsim: the simulator's command line.
//   envsim evaluate --snapshot FILE.json [--config FILE]   one slot, JSON to stdout
//   envsim run [--scenario S] [--controller kmeans|hover|random] [--episodes N] ...
//   envsim run --policy RUN/policy.tagw --method tag-mappo ...   a trained policy, greedy
//   envsim config [--scenario S] [--config FILE] [--set k=v]...   resolved YAML
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "services/envsim/env/snapshot.h"
#include "services/envsim/run/baseline_runner.h"

using namespace tag::envsim;
using tag::Status;
using tag::StatusOr;

namespace {

int Fail(const std::string& message) {
  std::fprintf(stderr, "envsim: error: %s\n", message.c_str());
  return 2;
}

// --policy against --controller, --method and --sample: a trained policy
// is loaded into `opt`, or the flags that need one are refused.
Status TakePolicyFlags(const std::string& policy_path, bool controller_given,
                       const std::string& policy_arch, int policy_hidden, const SimConfig& cfg,
                       BaselineRunOptions* opt) {
  if (policy_path.empty()) {
    if (opt->sample) return Status::Error("--sample is for a --policy");
    if (!opt->method.empty()) return Status::Error("--method is for --policy runs");
    return Status::Ok();
  }
  if (controller_given) return Status::Error("give --controller or --policy, not both");
  if (opt->method.empty()) return Status::Error("--policy needs --method (tag-mappo, mlp-mappo or qmix)");
  if (opt->sample && opt->method == "qmix")
    return Status::Error("--sample draws from a policy's softmax; QMIX's outputs are Q-values");
  StatusOr<tag::PolicyWeights> w =
      ReadPolicyFile(policy_path, UavNetworkEnv(cfg).spec(), policy_arch, policy_hidden);
  if (!w.ok()) return w.status();
  opt->controller = "policy";
  opt->policy = std::move(*w);
  return Status::Ok();
}

// The run itself: its folder and config.yaml, a line a slot (unless
// quiet) and one an episode, metrics.csv and trace.csv.
int RunAndRecord(const SimConfig& cfg, BaselineRunOptions opt, std::string run_dir,
                 const std::string& runs_root, bool quiet, bool no_trace) {
  const std::string method = opt.method.empty() ? opt.controller : opt.method;
  if (run_dir.empty())
    run_dir = (std::filesystem::path(runs_root) /
               DefaultRunName(method, cfg.scenario, opt.seed)).string();
  StatusOr<RunFolder> folder = RunFolder::Open(run_dir);
  if (!folder.ok()) return Fail(folder.status().message());
  if (Status s = folder->WriteConfig(SimConfigToYaml(cfg)); !s.ok()) return Fail(s.message());
  std::printf("envsim run: %s on %s, %d episode(s), seed %llu -> %s\n", method.c_str(),
              cfg.scenario.c_str(), opt.episodes, static_cast<unsigned long long>(opt.seed),
              run_dir.c_str());
  if (!quiet)
    std::printf("%7s %4s %8s %6s %11s %10s %4s %10s %5s %7s\n", "episode", "slot", "coverage",
                "jain", "sum_Mbps", "min_Mbps", "ho", "EE_Mb/J", "alive", "reward");
  auto on_slot = [&](int64_t ep, const StepResult& r, const UavNetworkEnv&) {
    if (quiet) return;
    const SlotMetrics& m = r.metrics;
    std::printf("%7lld %4d %8.3f %6.3f %11.2f %10.3f %4d %10.3f %5d %7.3f\n",
                static_cast<long long>(ep), r.slot, m.coverage, m.jain, m.sum_rate_bps / 1e6,
                m.min_rate_bps / 1e6, m.handoffs, m.energy_efficiency_bps_per_w / 1e6,
                m.alive_uavs, m.reward);
  };
  auto on_episode = [&](const tag::rollout::EpisodeRow& row) {
    std::printf(
        "episode %lld (%s): reward %.2f coverage %.3f jain %.3f handoffs %lld EE %.3f Mbit/J "
        "sum %.1f Mbit/s min %.3f Mbit/s alive_end %d\n",
        static_cast<long long>(row.episode), row.phase.c_str(), row.reward, row.coverage,
        row.jain, static_cast<long long>(row.handoffs), row.energy_efficiency_bps_per_w / 1e6,
        row.sum_rate_bps / 1e6, row.min_rate_bps / 1e6, row.alive_uavs_end);
    std::fflush(stdout);
  };
  opt.write_trace = !no_trace;
  Status s = RunBaseline(cfg, opt, *folder, on_slot, on_episode);
  if (!s.ok()) return Fail(s.message());
  if (no_trace)
    std::printf("wrote %s/metrics.csv\n", run_dir.c_str());
  else
    std::printf("wrote %s/metrics.csv and %s/trace.csv\n", run_dir.c_str(), run_dir.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"envsim: the 3D aerial-ground network simulator of TAG-MAPPO"};
  app.require_subcommand(1);

  std::string snapshot_path, config_path;
  auto* evaluate = app.add_subcommand("evaluate", "evaluate one deterministic slot of a snapshot");
  evaluate->add_option("--snapshot", snapshot_path, "snapshot JSON file")->required();
  evaluate->add_option("--config", config_path, "YAML config overriding the scenario preset");

  std::string scenario = "urban", run_dir, runs_root = "runs";
  std::vector<std::string> overrides;
  BaselineRunOptions opt;
  bool quiet = false;
  auto* run = app.add_subcommand("run", "run a built-in controller and record the run");
  run->add_option("--scenario", scenario, "urban, suburban or rural")
      ->check(CLI::IsMember(ScenarioNames()));
  run->add_option("--config", config_path, "YAML config (its keys override the preset)");
  run->add_option("--set", overrides, "override a config key: key=value (repeatable)");
  run->add_option("--controller", opt.controller, "kmeans, greedy, hover or random")
      ->check(CLI::IsMember({"kmeans", "greedy", "hover", "random"}));
  std::string policy_path;
  int policy_hidden = 64;
  std::string policy_arch = "mlp";
  run->add_option("--policy", policy_path, "run a trained policy file (greedy) instead");
  run->add_option("--method", opt.method, "the method the policy was trained with (for the CSVs)")
      ->check(CLI::IsMember({"tag-mappo", "mlp-mappo", "qmix"}));
  run->add_flag("--sample", opt.sample,
                "with --policy: draw each action from the policy, as in training (default: greedy)");
  run->add_option("--policy-arch", policy_arch, "the policy's architecture: mlp or attention")
      ->check(CLI::IsMember({"mlp", "attention"}));
  run->add_option("--policy-hidden", policy_hidden, "the policy's hidden width")
      ->check(CLI::Range(4, 4096));
  run->add_option("--user-slots", opt.user_slots, "slots whose user positions go to users.csv")
      ->delimiter(',');
  run->add_option("--episodes", opt.episodes, "episodes to run")->check(CLI::Range(1, 1000000000));
  run->add_option("--seed", opt.seed, "run seed");
  run->add_option("--phase", opt.phase, "schedule (by episode), standard, merging or evacuation")
      ->check(CLI::IsMember({"schedule", "standard", "merging", "evacuation"}));
  run->add_option("--run-dir", run_dir, "run folder (default: runs/<method-scenario-seed-time>)");
  run->add_flag("--quiet", quiet, "print one line per episode instead of per slot");
  bool no_trace = false;
  run->add_flag("--no-trace", no_trace, "write no trace.csv (long runs)");

  auto* config = app.add_subcommand("config", "print the resolved configuration as YAML");
  config->add_option("--scenario", scenario, "urban, suburban or rural")
      ->check(CLI::IsMember(ScenarioNames()));
  config->add_option("--config", config_path, "YAML config");
  config->add_option("--set", overrides, "override a config key: key=value (repeatable)");

  CLI11_PARSE(app, argc, argv);

  if (*evaluate) {
    StatusOr<nlohmann::json> out = EvaluateSnapshotFile(snapshot_path, config_path);
    if (!out.ok()) return Fail(out.status().message());
    std::cout << out->dump() << "\n";
    return 0;
  }

  const bool scenario_given = (run->count("--scenario") + config->count("--scenario")) > 0;
  StatusOr<SimConfig> cfg = LoadSimConfig(config_path, overrides, scenario_given ? scenario : "");
  if (!cfg.ok()) return Fail(cfg.status().message());

  if (*config) {
    std::cout << SimConfigToYaml(*cfg);
    return 0;
  }

  if (Status p = TakePolicyFlags(policy_path, run->count("--controller") > 0, policy_arch,
                                 policy_hidden, *cfg, &opt);
      !p.ok())
    return Fail(p.message());
  return RunAndRecord(*cfg, std::move(opt), run_dir, runs_root, quiet, no_trace);
}
