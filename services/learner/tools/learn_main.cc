// tag_learn: the in-process trainer (simulator + MAPPO in one process).
//   tag_learn train [--method tag-mappo|mlp-mappo|qmix] [--scenario S] [--episodes N]
//                   [--envs E] [--seed S] [--run-dir DIR] [--config FILE]
//                   [--set sim.key=v]... [--ppo key=v]... [--qmix key=v]...
// Bad input exits with status 2 and a line naming what is wrong.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>

#include "services/envsim/run/run_record.h"
#include "services/learner/run/critic_test.h"
#include "services/learner/run/trainer.h"
#include "services/learner/tools/training_flags.h"

namespace {

// One line per update: progress, the method's own numbers, timings, ETA.
void PrintProgress(const tag::learn::TrainReport& r, const std::string& method) {
  char numbers[96];
  if (method == "qmix")
    std::snprintf(numbers, sizeof numbers, "epsilon %.3f  td_loss %.4f", r.qmix.epsilon,
                  r.qmix.td_loss);
  else
    std::snprintf(numbers, sizeof numbers, "entropy %.3f  v_loss %.4f", r.entropy, r.value_loss);
  const double eta = (r.episodes_total - r.episodes_done) * r.seconds_per_episode;
  std::printf("episode %6lld/%lld  reward %7.2f  coverage %.3f  %s  "
              "%.1f ms/episode (rollout %.0f ms, update %.0f ms)  ETA %.0f s\n",
              static_cast<long long>(r.episodes_done), static_cast<long long>(r.episodes_total),
              r.reward, r.coverage, numbers, 1e3 * r.seconds_per_episode, 1e3 * r.rollout_s,
              1e3 * r.update_s, eta);
  std::fflush(stdout);
}

int Fail(const std::string& message) {
  std::fprintf(stderr, "tag_learn: error: %s\n", message.c_str());
  return tag::learn::kBadInputExit;
}

// tag_learn critic-test: the results as a table on stdout and a CSV.
int RunCriticTestCommand(const tag::learn::CriticTestOptions& opt, const std::string& scenario,
                         const std::string& config, std::vector<std::string> sets,
                         const std::vector<std::string>& ppo_overrides, const std::string& out) {
  sets.insert(sets.begin(), {"failure.mode=random", "failure.probability=1"});
  tag::StatusOr<tag::envsim::SimConfig> sim = tag::envsim::LoadSimConfig(config, sets, scenario);
  if (!sim.ok()) return Fail(sim.status().message());
  tag::learn::PpoConfig ppo;
  tag::ConfigSchema schema = tag::learn::PpoConfigSchema(ppo);
  for (const std::string& o : ppo_overrides)
    if (tag::Status s = schema.Override(o); !s.ok()) return Fail("--ppo: " + s.message());
  tag::StatusOr<std::vector<tag::learn::CriticTestResult>> res =
      tag::learn::RunCriticTest(*sim, opt, ppo);
  if (!res.ok()) return Fail(res.status().message());
  std::FILE* csv = out.empty() ? nullptr : std::fopen(out.c_str(), "w");
  if (!out.empty() && !csv) return Fail("cannot write '" + out + "'");
  if (csv)
    std::fprintf(csv, "critic,critic_hidden,explained_variance,explained_variance_after_failure,"
                      "final_train_loss,steps,steps_run,validation_explained_variance,"
                      "train_samples,validation_samples,test_samples,test_samples_after_failure\n");
  std::printf("critic        EV (held out)  EV 30 slots after the failure  final loss  steps (run)"
              "  EV validation  samples train/validation/test/after\n");
  for (const auto& r : *res) {
    std::printf("%-12s  %13.4f  %30.4f  %10.4g  %5d (%d)  %13.4f  %lld/%lld/%lld/%lld\n",
                r.critic.c_str(), r.explained_variance, r.explained_variance_after_failure,
                r.final_train_loss, r.steps, r.steps_run, r.validation_explained_variance,
                static_cast<long long>(r.train_samples), static_cast<long long>(r.validation_samples),
                static_cast<long long>(r.test_samples),
                static_cast<long long>(r.test_samples_after_failure));
    if (csv)
      std::fprintf(csv, "%s,%d,%.6g,%.6g,%.6g,%d,%d,%.6g,%lld,%lld,%lld,%lld\n", r.critic.c_str(),
                   r.critic_hidden, r.explained_variance, r.explained_variance_after_failure,
                   r.final_train_loss, r.steps, r.steps_run, r.validation_explained_variance,
                   static_cast<long long>(r.train_samples),
                   static_cast<long long>(r.validation_samples),
                   static_cast<long long>(r.test_samples),
                   static_cast<long long>(r.test_samples_after_failure));
  }
  if (csv) std::fclose(csv);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tag_learn: train TAG-MAPPO, MLP-MAPPO or QMIX in-process"};
  app.require_subcommand(1);
  auto* train = app.add_subcommand("train", "train and record a run (resumes a cut-off run)");
  tag::learn::TrainingFlags flags;
  tag::learn::AddTrainingFlags(train, &flags);
  int num_envs = 8;
  train->add_option("--envs", num_envs, "environments per update")->check(CLI::Range(1, 1024));
  int64_t stop_at = 0;
  train->add_option("--stop-at", stop_at,
                    "stop with a checkpoint once this many episodes are done, on the schedule "
                    "of --episodes (the same command with a later --stop-at goes on exactly)")
      ->check(CLI::Range(int64_t{1}, int64_t{1000000000}));
  int snapshots = 10;
  train->add_option("--snapshots", snapshots,
                    "keep the policy at this many evenly spaced points of the run as "
                    "policies/policy-<episodes>.tagw (0: none)")
      ->check(CLI::Range(0, 1000));
  bool quiet = false;
  train->add_flag("--quiet", quiet, "print only the final line");
  auto* critic_test = app.add_subcommand(
      "critic-test", "fit each critic to a frozen policy's episodes, score on held-out ones");
  tag::learn::CriticTestOptions ct;
  std::string ct_scenario, ct_config;
  std::vector<std::string> ct_sets, ct_ppo;
  std::string ct_out;
  critic_test->add_option("--policy", ct.policy_file, "the frozen policy (a policy.tagw)")->required();
  critic_test->add_option("--policy-arch", ct.policy_arch, "mlp or attention")
      ->check(CLI::IsMember({"mlp", "attention"}));
  critic_test->add_option("--scenario", ct_scenario, "urban, suburban or rural")
      ->check(CLI::IsMember(tag::envsim::ScenarioNames()));
  critic_test->add_option("--config", ct_config, "simulator YAML config");
  critic_test->add_option("--set", ct_sets,
                          "simulator override (after failure.mode=random, failure.probability=1: "
                          "a failure in every episode)");
  critic_test->add_option("--ppo", ct_ppo, "critic settings: critic_lr, critic_hidden, huber_delta...");
  critic_test->add_option("--episodes", ct.episodes, "episodes collected")->check(CLI::Range(2, 1000000));
  critic_test->add_option("--envs", ct.num_envs, "environments per iteration")->check(CLI::Range(1, 1024));
  critic_test->add_option("--held-out", ct.held_out, "share of the iterations scored")
      ->check(CLI::Range(0.01, 0.99));
  critic_test->add_option("--steps", ct.steps, "optimiser steps per critic, at most")
      ->check(CLI::Range(1, 10000000));
  critic_test->add_option("--validation", ct.validation,
                          "share of the fitting iterations scored for early stopping (0: fit --steps)")
      ->check(CLI::Range(0.0, 0.99));
  critic_test->add_option("--check-every", ct.check_every, "steps between validation scores")
      ->check(CLI::Range(1, 10000000));
  critic_test->add_option("--patience", ct.patience, "checks without a better score before stopping")
      ->check(CLI::Range(1, 1000000));
  critic_test->add_option("--minibatch", ct.minibatch, "samples per step")->check(CLI::Range(1, 1 << 20));
  critic_test->add_option("--seed", ct.seed, "seed of the episodes, choices and fits");
  critic_test->add_option("--critics", ct.critics, "tag, mlp, mlp-w<width> (repeatable)");
  critic_test->add_option("--out", ct_out, "write the results here as CSV");
  CLI11_PARSE(app, argc, argv);
  if (*critic_test) return RunCriticTestCommand(ct, ct_scenario, ct_config, ct_sets, ct_ppo, ct_out);

  tag::StatusOr<tag::learn::TrainingSettings> settings = tag::learn::ReadTrainingFlags(flags);
  if (!settings.ok()) return Fail(settings.status().message());
  tag::learn::TrainerOptions opt;
  opt.method = flags.method;
  opt.episodes = flags.episodes;
  opt.num_envs = num_envs;
  opt.seed = flags.seed;
  opt.checkpoint_every = flags.checkpoint_every;
  opt.snapshots = snapshots;
  opt.stop_at_episodes = stop_at;
  opt.run_dir = !flags.run_dir.empty()
                    ? flags.run_dir
                    : (std::filesystem::path("runs") /
                       tag::envsim::DefaultRunName(opt.method, settings->sim.scenario, opt.seed))
                          .string();
  std::printf("tag_learn train: %s on %s, %d episodes, %d envs per update, seed %llu -> %s\n",
              opt.method.c_str(), settings->sim.scenario.c_str(), opt.episodes, opt.num_envs,
              static_cast<unsigned long long>(opt.seed), opt.run_dir.c_str());
  tag::learn::TrainReport last;
  tag::learn::Trainer trainer(settings->sim, opt, settings->ppo, settings->qmix);
  tag::Status s = trainer.Run([&](const tag::learn::TrainReport& r) {
    last = r;
    if (!quiet) PrintProgress(r, opt.method);
  });
  if (!s.ok()) return Fail(s.message());
  std::printf("done: %lld episodes, policy version %llu, %.1f s; wrote %s/metrics.csv\n",
              static_cast<long long>(last.episodes_done),
              static_cast<unsigned long long>(last.policy_version), last.wall_time_s,
              opt.run_dir.c_str());
  return 0;
}
