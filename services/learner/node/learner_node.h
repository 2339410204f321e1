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
#include <functional>
#include <memory>
#include <string>

#include "common/dds/dds.h"
#include "common/status.h"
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
};

class LearnerNode {
 public:
  Status Configure(const LearnerOptions& opt);
  // Trains until the episodes are done (then tells envsims to shut down) or
  // Stop() (then writes a final checkpoint).
  Status Run(const std::function<void(const TrainReport&)>& on_update);
  void Stop() { stop_ = true; }
  uint64_t dropped_steps() const { return dropped_steps_; }
  std::vector<std::string> DropReport() const { return dds_.DropReport(); }
  void AddDropsTo(RunSummary* summary) const { dds_.AddDropsTo(summary); }
  uint64_t stale_slots() const { return stale_slots_; }
  // Where this start began: the episode of the checkpoint it resumed from
  // (-1: a fresh run), and the episodes done now.
  int64_t resumed_at_episode() const { return resumed_at_episode_; }
  int64_t episodes_done() const;

 private:
  void PublishPolicy();
  void PublishProgress(const TrainReport& rep);  // for the monitor (tag/v1/learner/progress)

  LearnerOptions opt_;
  envsim::EnvSpec spec_;
  std::unique_ptr<LearnerSession> session_;
  dds::DdsContext dds_;
  std::unique_ptr<dds::EnvelopeWriter> policy_writer_, control_writer_, progress_writer_;
  std::unique_ptr<dds::EnvelopeReader> rollout_reader_;
  std::atomic<bool> stop_{false};
  uint64_t dropped_steps_ = 0, stale_slots_ = 0;
  uint64_t instance_ = 0;  // random per start (Control.learner_instance)
  int64_t resumed_at_episode_ = -1;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_NODE_LEARNER_NODE_H_
