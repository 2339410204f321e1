// LearnerNode: the GBS control plane as a DDS service.
//
// It publishes the current policy (tag/v1/learner/policy, latched) and a
// RUN_ITERATION command (tag/v1/learner/control), gathers the iteration's
// rollout steps from every envsim (tag/v1/env/rollout), runs the update
// (TAG-MAPPO, MLP-MAPPO or QMIX) through the same LearnerSession as the
// in-process trainer (metrics.csv, train.csv, atomic checkpoints, resume),
// and publishes the new weights (for QMIX with the exploration epsilon).
// Synchronous: the next iteration asks for the new version, and actors answer
// only once they run it, so training stays on-policy.  A message that does
// not parse or does not fit the run's shape is dropped and counted.
#ifndef SERVICES_LEARNER_NODE_LEARNER_NODE_H_
#define SERVICES_LEARNER_NODE_LEARNER_NODE_H_

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>

#include "common/dds/dds.h"
#include "common/status.h"
#include "messages.pb.h"
#include "services/envsim/env/sim_config.h"
#include "services/learner/run/session.h"

namespace tag::learn {

struct LearnerOptions {
  SessionOptions session;
  PpoConfig ppo;
  QmixConfig qmix;
  envsim::SimConfig sim;
  int num_envsims = 1;
  int envs_per_envsim = 8;
  int domain = 0;
  std::string profile_file;
  double iteration_timeout_s = 600;  // no rollout step for this long: give up
  // Asynchronous mode: envsims collect the next rollout while the learner
  // updates, actors answer with whatever weights they run, and slots acted
  // with weights more than `max_policy_lag` versions old are dropped from
  // learning (counted).  Synchronous (default): exactly on-policy.
  bool async = false;
  int max_policy_lag = 2;
  // Exclusive ownership of the learner's topics: of two live learners the
  // readers hear the stronger (a launcher gives each start a higher one).
  uint32_t ownership_strength = 1;
  // A standby learner: it opens nothing of the run and writes nothing until
  // the learner it backs up is gone (its control writer unmatched: its
  // participant's lease ran out), then resumes from the newest checkpoint
  // of the run folder and carries on (WaitAsStandby).
  bool standby = false;
  // After the run's SHUTDOWN, how long the learner stays at most for the
  // envsims to hear it (LearnerNode::SendShutdown); 0: it leaves at once
  // (a check that resumes a finished run with no envsim).
  double shutdown_wait_s = 30.0;
};

// The exit status of a learner that stopped because a later learner (its
// standby, after a partition cut it off) took over its run folder.
inline constexpr int kExitSuperseded = 4;

class LearnerNode {
 public:
  Status Configure(const LearnerOptions& opt);
  // Trains until the episodes are done (then tells envsims to shut down) or
  // Stop() (then writes a final checkpoint).
  Status Run(const std::function<void(const TrainReport&)>& on_update);
  // Standby only: waits until the active learner is gone, then takes over
  // (*took_over true, the session open, ready to Run) - or until the run
  // finished (its SHUTDOWN seen) or Stop() (*took_over false).
  Status WaitAsStandby(bool* took_over);
  void Stop() { stop_ = true; }
  // Stopped because this process was frozen past its DDS lease: it must
  // exit with dds::kExitFrozen (DdsContext::WatchForFreezes).
  bool frozen() const { return dds_.frozen(); }
  // Run (or WaitAsStandby's takeover) ended because another learner holds
  // the run folder now: this one wrote nothing after it lost it and must
  // exit with kExitSuperseded.
  bool superseded() const { return superseded_; }
  uint64_t dropped_steps() const { return dropped_steps_; }
  std::vector<std::string> DropReport() const { return dds_.DropReport(); }
  void AddDropsTo(RunSummary* summary) const { dds_.AddDropsTo(summary); }
  uint64_t stale_slots() const { return stale_slots_; }
  // Times the weights and the iteration's command went out again (nothing
  // of the iteration came for kResendAfter).
  uint64_t resent_commands() const { return resent_commands_; }
  // Iterations an envsim was asked to run again (part of its rollout lost
  // to a partition), and the gaps in rollout steps that were seen.
  uint64_t repeated_iterations() const { return repeated_iterations_; }
  uint64_t rollout_gaps() const { return rollout_gaps_; }
  // Where this start began: the episode of the checkpoint it resumed from
  // (-1: a fresh run), and the episodes done now.
  int64_t resumed_at_episode() const { return resumed_at_episode_; }
  int64_t episodes_done() const;

 private:
  // Opens the session (resuming from the run folder's newest checkpoint)
  // and creates the writers: at start, or at a standby's takeover.
  Status Activate();
  void PublishPolicy();
  void PublishProgress(const TrainReport& rep);  // for the monitor (tag/v1/learner/progress)
  // The end of a run: SHUTDOWN, and the wait (bounded) until `envsims` have heard it.
  void SendShutdown(int envsims);
  // RUN_ITERATION `iteration` from episode `first` (command_, kept for a resend).
  void SendIteration(uint64_t iteration, int64_t first);
  struct Collection;
  // Gathers one iteration's rollout from every envsim into the session
  // (resending the command while nothing comes; asking an envsim that lost
  // steps to a partition to repeat it); an error only if no step came for
  // iteration_timeout_s.
  Status CollectRollout(Collection* c);
  void TakeStep(const dds::Sample& s, Collection* c);  // one rollout step, checked
  void WatchRolloutWriters(Collection* c);  // a writer matched again: its steps were lost
  void AskRepeat(Collection* c, int envsim, const char* why);

  LearnerOptions opt_;
  rollout::EnvSpec spec_;
  std::unique_ptr<LearnerSession> session_;
  std::atomic<bool> stop_{false};  // before dds_: its freeze watch may set it until dds_ is gone
  dds::DdsContext dds_;
  std::unique_ptr<dds::EnvelopeWriter> policy_writer_, control_writer_, progress_writer_;
  std::unique_ptr<dds::EnvelopeReader> rollout_reader_;
  std::unique_ptr<dds::EnvelopeReader> standby_control_reader_;  // the active learner's commands
  uint64_t dropped_steps_ = 0, stale_slots_ = 0, resent_commands_ = 0;
  uint64_t repeated_iterations_ = 0, rollout_gaps_ = 0;
  static constexpr std::chrono::seconds kResendAfter{1};
  uint64_t instance_ = 0;  // random per start (Control.learner_instance)
  msg::Control command_;   // the latest iteration command, as sent
  // Which envsim each rollout writer is, and the writers whose match was
  // lost (a partition past the lease, or a death): kept across iterations.
  std::map<uint64_t, int> writer_envsim_;
  std::set<uint64_t> lost_writers_;
  int64_t resumed_at_episode_ = -1;
  bool superseded_ = false;
  // Checks the run folder's fence at most every kFenceEvery while waiting
  // for a rollout: a learner cut off from envsim sees a takeover there.
  Status CheckFence(bool now);
  Status Failed(Status s);  // `s`, noting a takeover if that is why it failed
  std::chrono::steady_clock::time_point fence_checked_{};
  static constexpr std::chrono::milliseconds kFenceEvery{200};
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_NODE_LEARNER_NODE_H_
