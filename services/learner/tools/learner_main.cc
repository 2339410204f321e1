// learner: TAG-MAPPO / MLP-MAPPO training as a DDS service (the GBS control
// plane).  SIGINT/SIGTERM: a final checkpoint, then exit.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <spdlog/spdlog.h>

#include "common/signals.h"
#include "services/learner/node/learner_node.h"

int main(int argc, char** argv) {
  CLI::App app{"learner: MAPPO training over DDS"};
  tag::learn::LearnerOptions opt;
  std::string scenario, config_path;
  std::vector<std::string> overrides, ppo_overrides, qmix_overrides;
  app.add_option("--method", opt.session.method, "tag-mappo, mlp-mappo or qmix")
      ->check(CLI::IsMember({"tag-mappo", "mlp-mappo", "qmix"}));
  app.add_option("--scenario", scenario, "urban, suburban or rural")
      ->check(CLI::IsMember(tag::envsim::ScenarioNames()));
  app.add_option("--config", config_path, "simulator YAML config");
  app.add_option("--set", overrides, "simulator override key=value (repeatable)");
  app.add_option("--ppo", ppo_overrides, "MAPPO override key=value (repeatable)");
  app.add_option("--qmix", qmix_overrides, "QMIX override key=value (repeatable)");
  app.add_option("--episodes", opt.session.episodes, "episodes to train")->check(CLI::Range(1, 1000000000));
  app.add_option("--seed", opt.session.seed, "run seed");
  app.add_option("--run-dir", opt.session.run_dir, "run folder (an existing one is resumed)")
      ->required();
  app.add_option("--checkpoint-every", opt.session.checkpoint_every, "updates between checkpoints")
      ->check(CLI::Range(1, 1000000000));
  app.add_option("--envsims", opt.num_envsims, "envsim processes")->check(CLI::Range(1, 1024));
  app.add_option("--envs", opt.envs_per_envsim, "environments per envsim")
      ->check(CLI::Range(1, 4096));
  app.add_option("--domain", opt.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_flag("--async", opt.async, "asynchronous: collect while updating, bounded policy lag");
  app.add_option("--max-policy-lag", opt.max_policy_lag, "async: oldest usable weights (versions)")
      ->check(CLI::Range(0, 1000));
  app.add_option("--profile", opt.profile_file, "Fast DDS XML profiles")->required();
  CLI11_PARSE(app, argc, argv);
  spdlog::flush_on(spdlog::level::info);  // logs are read live (launcher, tests)
  auto sim = tag::envsim::LoadSimConfig(config_path, overrides, scenario);
  if (!sim.ok()) {
    spdlog::error("learner: {}", sim.status().message());
    return EXIT_FAILURE;
  }
  opt.sim = *sim;
  opt.session.scenario = sim->scenario;
  tag::ConfigSchema schema = tag::learn::PpoConfigSchema(opt.ppo);
  for (const auto& o : ppo_overrides)
    if (tag::Status s = schema.Override(o); !s.ok()) {
      spdlog::error("learner: --ppo: {}", s.message());
      return EXIT_FAILURE;
    }
  tag::ConfigSchema qmix_schema = tag::learn::QmixConfigSchema(opt.qmix);
  for (const auto& o : qmix_overrides)
    if (tag::Status s = qmix_schema.Override(o); !s.ok()) {
      spdlog::error("learner: --qmix: {}", s.message());
      return EXIT_FAILURE;
    }
  const bool qmix = opt.session.method == "qmix";
  if ((qmix && !ppo_overrides.empty()) || (!qmix && !qmix_overrides.empty())) {
    spdlog::error("learner: --ppo is for the MAPPO methods, --qmix for method qmix");
    return EXIT_FAILURE;
  }
  opt.session.config_yaml = tag::envsim::SimConfigToYaml(*sim);
  tag::learn::LearnerNode node;
  if (tag::Status s = node.Configure(opt); !s.ok()) {
    spdlog::error("learner: {}", s.message());
    return EXIT_FAILURE;
  }
  tag::StopOnSignals(&node);
  tag::Status s = node.Run([&](const tag::learn::TrainReport& r) {
    const double eta = (r.episodes_total - r.episodes_done) * r.seconds_per_episode;
    std::printf("episode %6lld/%lld  reward %7.2f  coverage %.3f  %s %.3f  policy v%llu  "
                "%.1f ms/episode  %.0f agent-steps/s  ETA %.0f s\n",
                static_cast<long long>(r.episodes_done), static_cast<long long>(r.episodes_total),
                r.reward, r.coverage, qmix ? "epsilon" : "entropy", r.entropy,
                static_cast<unsigned long long>(r.policy_version),
                1e3 * r.seconds_per_episode, r.env_steps_per_s, eta);
    std::fflush(stdout);
  });
  for (const std::string& line : node.DropReport()) spdlog::info("learner: {}", line);
  if (!s.ok()) {
    spdlog::error("learner: {}", s.message());
    return EXIT_FAILURE;
  }
  std::printf("learner: done; dropped %llu malformed rollout steps, %llu stale slots\n",
              static_cast<unsigned long long>(node.dropped_steps()),
              static_cast<unsigned long long>(node.stale_slots()));
  return EXIT_SUCCESS;
}
