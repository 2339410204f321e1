// tag_learn: the in-process trainer (simulator + MAPPO in one process).
//   tag_learn train [--method tag-mappo|mlp-mappo|qmix] [--scenario S] [--episodes N]
//                   [--envs E] [--seed S] [--run-dir DIR] [--config FILE]
//                   [--set sim.key=v]... [--ppo key=v]... [--qmix key=v]...
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>

#include "services/envsim/run_record.h"
#include "services/learner/run/trainer.h"

namespace {

// One line per update: progress, the method's own numbers, timings, ETA.
void PrintProgress(const tag::learn::TrainReport& r, const char* method_numbers) {
  const double eta = (r.episodes_total - r.episodes_done) * r.seconds_per_episode;
  std::printf("episode %6lld/%lld  reward %7.2f  coverage %.3f  %s  "
              "%.1f ms/episode (rollout %.0f ms, update %.0f ms)  ETA %.0f s\n",
              static_cast<long long>(r.episodes_done), static_cast<long long>(r.episodes_total),
              r.reward, r.coverage, method_numbers, 1e3 * r.seconds_per_episode, 1e3 * r.rollout_s,
              1e3 * r.update_s, eta);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tag_learn: train TAG-MAPPO, MLP-MAPPO or QMIX in-process"};
  app.require_subcommand(1);
  auto* train = app.add_subcommand("train", "train and record a run (resumes a cut-off run)");
  tag::learn::TrainerOptions opt;
  std::string scenario = "urban", config_path;
  std::vector<std::string> sim_overrides, ppo_overrides, qmix_overrides;
  bool quiet = false;
  train->add_option("--method", opt.method, "tag-mappo, mlp-mappo or qmix")
      ->check(CLI::IsMember({"tag-mappo", "mlp-mappo", "qmix"}));
  train->add_option("--scenario", scenario, "urban, suburban or rural")
      ->check(CLI::IsMember(tag::envsim::ScenarioNames()));
  train->add_option("--episodes", opt.episodes, "episodes to train")->check(CLI::Range(1, 1000000000));
  train->add_option("--envs", opt.num_envs, "environments per update")->check(CLI::Range(1, 1024));
  train->add_option("--seed", opt.seed, "run seed");
  train->add_option("--run-dir", opt.run_dir, "run folder (an existing one is resumed)");
  train->add_option("--config", config_path, "simulator YAML config");
  train->add_option("--set", sim_overrides, "simulator override key=value (repeatable)");
  train->add_option("--ppo", ppo_overrides, "MAPPO override key=value (repeatable)");
  train->add_option("--qmix", qmix_overrides, "QMIX override key=value (repeatable)");
  train->add_option("--checkpoint-every", opt.checkpoint_every, "updates between checkpoints")
      ->check(CLI::Range(1, 1000000000));
  train->add_flag("--quiet", quiet, "print only the final line");
  CLI11_PARSE(app, argc, argv);

  auto fail = [](const std::string& m) {
    std::fprintf(stderr, "tag_learn: error: %s\n", m.c_str());
    return 2;
  };
  const bool scenario_given = train->count("--scenario") > 0;
  auto sim = tag::envsim::LoadSimConfig(config_path, sim_overrides, scenario_given ? scenario : "");
  if (!sim.ok()) return fail(sim.status().message());
  tag::learn::PpoConfig ppo;
  tag::ConfigSchema schema = tag::learn::PpoConfigSchema(ppo);
  for (const auto& o : ppo_overrides) {
    tag::Status s = schema.Override(o);
    if (!s.ok()) return fail("--ppo: " + s.message());
  }
  tag::learn::QmixConfig qmix;
  tag::ConfigSchema qmix_schema = tag::learn::QmixConfigSchema(qmix);
  for (const auto& o : qmix_overrides) {
    tag::Status s = qmix_schema.Override(o);
    if (!s.ok()) return fail("--qmix: " + s.message());
  }
  if (opt.method == "qmix" && !ppo_overrides.empty()) return fail("--ppo is for the MAPPO methods");
  if (opt.method != "qmix" && !qmix_overrides.empty()) return fail("--qmix is for method qmix");
  if (opt.run_dir.empty())
    opt.run_dir = (std::filesystem::path("runs") /
                   tag::envsim::DefaultRunName(opt.method, sim->scenario, opt.seed)).string();
  std::printf("tag_learn train: %s on %s, %d episodes, %d envs per update, seed %llu -> %s\n",
              opt.method.c_str(), sim->scenario.c_str(), opt.episodes, opt.num_envs,
              static_cast<unsigned long long>(opt.seed), opt.run_dir.c_str());
  tag::learn::TrainReport last;
  tag::learn::Trainer trainer(*sim, opt, ppo, qmix);
  tag::Status s = trainer.Run([&](const tag::learn::TrainReport& r) {
    last = r;
    if (quiet) return;
    char extra[96];
    if (opt.method == "qmix")  // the session reports epsilon and the TD loss in these fields
      std::snprintf(extra, sizeof extra, "epsilon %.3f  td_loss %.4f", r.entropy, r.value_loss);
    else
      std::snprintf(extra, sizeof extra, "entropy %.3f  v_loss %.4f", r.entropy, r.value_loss);
    PrintProgress(r, extra);
  });
  if (!s.ok()) return fail(s.message());
  std::printf("done: %lld episodes, policy version %llu, %.1f s; wrote %s/metrics.csv\n",
              static_cast<long long>(last.episodes_done),
              static_cast<unsigned long long>(last.policy_version), last.wall_time_s,
              opt.run_dir.c_str());
  return 0;
}
