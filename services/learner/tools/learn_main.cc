// tag_learn: the in-process trainer (simulator + MAPPO in one process).
//   tag_learn train [--method tag-mappo|mlp-mappo|qmix] [--scenario S] [--episodes N]
//                   [--envs E] [--seed S] [--run-dir DIR] [--config FILE]
//                   [--set sim.key=v]... [--ppo key=v]... [--qmix key=v]...
// Bad input exits with status 2 and a line naming what is wrong.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>

#include "services/envsim/run/run_record.h"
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
  CLI11_PARSE(app, argc, argv);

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
