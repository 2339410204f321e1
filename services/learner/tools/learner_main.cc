// learner: TAG-MAPPO / MLP-MAPPO / QMIX training as a DDS service (the GBS
// control plane).  SIGINT/SIGTERM: a final checkpoint, then exit.  Bad input
// exits with status 2 and a line naming what is wrong, as tag_learn does.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <spdlog/spdlog.h>

#include "common/run_summary.h"
#include "common/signals.h"
#include "services/learner/node/learner_node.h"
#include "services/learner/tools/training_flags.h"

namespace {

void PrintProgress(const tag::learn::TrainReport& r, bool qmix) {
  const double eta = (r.episodes_total - r.episodes_done) * r.seconds_per_episode;
  std::printf("episode %6lld/%lld  reward %7.2f  coverage %.3f  %s %.3f  policy v%llu  "
              "%.1f ms/episode  %.0f agent-steps/s  ETA %.0f s\n",
              static_cast<long long>(r.episodes_done), static_cast<long long>(r.episodes_total),
              r.reward, r.coverage, qmix ? "epsilon" : "entropy", qmix ? r.qmix.epsilon : r.entropy,
              static_cast<unsigned long long>(r.policy_version), 1e3 * r.seconds_per_episode,
              r.env_steps_per_s, eta);
  std::fflush(stdout);
}

int Fail(const std::string& message) {
  spdlog::error("learner: {}", message);
  return tag::learn::kBadInputExit;
}

// The service's own flags: envsims, DDS, standby, the shutdown's bound.
void AddServiceFlags(CLI::App* app, tag::learn::LearnerOptions* opt) {
  app->add_option("--envsims", opt->num_envsims, "envsim processes")->check(CLI::Range(1, 1024));
  app->add_option("--envs", opt->envs_per_envsim, "environments per envsim")
      ->check(CLI::Range(1, 4096));
  app->add_option("--domain", opt->domain, "DDS domain id")->check(CLI::Range(0, 232));
  app->add_flag("--async", opt->async, "asynchronous: collect while updating, bounded policy lag");
  app->add_option("--max-policy-lag", opt->max_policy_lag, "async: oldest usable weights (versions)")
      ->check(CLI::Range(0, 1000));
  app->add_option("--profile", opt->profile_file, "Fast DDS XML profiles")->required();
  app->add_flag("--standby", opt->standby,
               "a standby learner: writes nothing until the active learner's DDS liveliness "
               "is lost, then resumes from the run folder's newest checkpoint and carries on");
  app->add_option("--ownership-strength", opt->ownership_strength,
                 "DDS ownership strength of this learner's writers: of two live learners the "
                 "stronger is heard (the launcher gives each start a higher one)")
      ->check(CLI::Range(1, 1000000));
  app->add_option("--shutdown-wait", opt->shutdown_wait_s,
                 "after the run's end, seconds to stay at most for the envsims to hear it "
                 "(default 30; 0: leave at once)")
      ->check(CLI::Range(0.0, 3600.0));
}

void FillOptions(const tag::learn::TrainingSettings& settings, const tag::learn::TrainingFlags& flags,
                 tag::learn::LearnerOptions* opt) {
  opt->sim = settings.sim;
  opt->ppo = settings.ppo;
  opt->qmix = settings.qmix;
  opt->session.method = flags.method;
  opt->session.scenario = opt->sim.scenario;
  opt->session.episodes = flags.episodes;
  opt->session.seed = flags.seed;
  opt->session.run_dir = flags.run_dir;
  opt->session.checkpoint_every = flags.checkpoint_every;
  opt->session.config_yaml = tag::envsim::SimConfigToYaml(opt->sim);
}

// summary.json of a start that trained (or took over and trained).
void WriteSummary(const tag::learn::LearnerNode& node, const tag::learn::TrainingFlags& flags,
                  bool standby, int64_t updates, const tag::Status& s, const std::string& path) {
  tag::RunSummary summary("learner");
  summary["method"] = flags.method;
  summary["standby"] = standby;
  summary["took_over"] = standby;  // a standby that got here took over
  summary["episodes_asked"] = flags.episodes;
  summary["episodes_done"] = node.episodes_done();
  summary["resumed_at_episode"] = node.resumed_at_episode();  // -1: a fresh start
  summary["updates_this_start"] = updates;
  summary["dropped_rollout_steps"] = node.dropped_steps();
  summary["stale_slots"] = node.stale_slots();
  summary["resent_commands"] = node.resent_commands();
  summary["repeated_iterations"] = node.repeated_iterations();
  summary["rollout_gaps"] = node.rollout_gaps();
  summary["error"] = s.ok() ? "" : s.message();
  summary["superseded"] = node.superseded();
  node.AddDropsTo(&summary);
  if (tag::Status w = summary.Write(path); !w.ok()) spdlog::error("learner: {}", w.message());
}

// A standby that was never needed: the run finished (or a stop) first.
int StandbyNotNeeded(const tag::learn::LearnerNode& node, const std::string& path) {
  tag::RunSummary summary("learner");
  summary["standby"] = true;
  summary["took_over"] = false;
  if (tag::Status w = summary.Write(path); !w.ok()) spdlog::error("learner: {}", w.message());
  return node.frozen() ? tag::dds::kExitFrozen : EXIT_SUCCESS;
}

// The exit status of a start that ran: its outcome, said once.
int Finish(const tag::learn::LearnerNode& node, const tag::Status& s) {
  if (node.superseded()) {
    // Cut off (not dead) long enough for the standby to take over: it owns
    // the run now, and this learner wrote nothing after losing it.
    spdlog::warn("learner: stepping down: {}", s.message());
    return tag::learn::kExitSuperseded;
  }
  if (!s.ok()) {
    spdlog::error("learner: {}", s.message());
    return EXIT_FAILURE;
  }
  if (node.frozen()) return tag::dds::kExitFrozen;  // checkpointed: resumed by the next start
  std::printf("learner: done; dropped %llu malformed rollout steps, %llu stale slots\n",
              static_cast<unsigned long long>(node.dropped_steps()),
              static_cast<unsigned long long>(node.stale_slots()));
  return EXIT_SUCCESS;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"learner: MAPPO or QMIX training over DDS"};
  tag::learn::TrainingFlags flags;
  tag::learn::AddTrainingFlags(&app, &flags);
  app.get_option("--run-dir")->required();
  tag::learn::LearnerOptions opt;
  AddServiceFlags(&app, &opt);
  std::string summary_path;
  app.add_option("--summary", summary_path, "write the run's counters here as JSON at exit");
  CLI11_PARSE(app, argc, argv);
  spdlog::flush_on(spdlog::level::info);  // logs are read live (launcher, tests)
  tag::StatusOr<tag::learn::TrainingSettings> settings = tag::learn::ReadTrainingFlags(flags);
  if (!settings.ok()) return Fail(settings.status().message());
  FillOptions(*settings, flags, &opt);
  tag::learn::LearnerNode node;
  if (tag::Status s = node.Configure(opt); !s.ok()) {
    spdlog::error("learner: {}", s.message());
    return EXIT_FAILURE;
  }
  tag::StopOnSignals(&node);
  if (opt.standby) {
    bool took_over = false;
    if (tag::Status w = node.WaitAsStandby(&took_over); !w.ok()) {
      spdlog::error("learner: {}", w.message());
      return EXIT_FAILURE;
    }
    if (!took_over) return StandbyNotNeeded(node, summary_path);
  }
  const bool qmix = flags.method == "qmix";
  int64_t updates = 0;
  tag::Status s = node.Run([&](const tag::learn::TrainReport& r) {
    ++updates;
    PrintProgress(r, qmix);
  });
  for (const std::string& line : node.DropReport()) spdlog::info("learner: {}", line);
  WriteSummary(node, flags, opt.standby, updates, s, summary_path);
  return Finish(node, s);
}
