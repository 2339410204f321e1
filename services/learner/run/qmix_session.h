// QmixSession: the LearnerSession of the QMIX baseline.  Each iteration's
// rollout goes into the replay buffer row by row (AddRow); Update takes the
// configured gradient steps and records the episodes; epsilon-greedy
// exploration is annealed by the share of episodes done.  Checkpoints hold
// the networks, optimiser, RNG and the replay buffer (not in the final one:
// a finished run is never resumed), so a resumed run equals an
// uninterrupted one.
#ifndef SERVICES_LEARNER_RUN_QMIX_SESSION_H_
#define SERVICES_LEARNER_RUN_QMIX_SESSION_H_

#include <memory>

#include "services/learner/qmix/qmix_config.h"
#include "services/learner/run/session.h"

namespace tag::learn {

class QmixSession : public LearnerSession {
 public:
  static StatusOr<std::unique_ptr<QmixSession>> Open(const SessionOptions& opt,
                                                     const rollout::EnvSpec& spec,
                                                     const QmixConfig& cfg);
  ~QmixSession() override;

  int64_t episodes_done() const override;
  int64_t update() const override;
  bool resumed() const override;
  uint64_t policy_version() const override;
  PolicyWeights Policy() const override;
  double exploration_epsilon() const override;

  void BeginRollout() override;
  void AddRow(int t, int first_env, const rollout::StepRecord& rec) override;
  StatusOr<TrainReport> Update(std::vector<rollout::EpisodeRow> rows, uint64_t behaviour_version,
                               double rollout_s) override;
  Status Checkpoint() override;
  Status StillHoldsRunFolder() const override;

 private:
  QmixSession();
  Status Save(bool with_replay);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_RUN_QMIX_SESSION_H_
