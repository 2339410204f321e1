// LearnerSession: the learner's side of a training run, shared by the
// in-process Trainer and the distributed LearnerNode.  A session owns the
// learner (MAPPO: TrainingSession; QMIX: QmixSession, qmix_session.h), the
// run folder (config.yaml, metrics.csv, train.csv, checkpoints/,
// policy.tagw), resumes from the newest checkpoint, takes each iteration's
// rollout row by row, records finished episodes, and checkpoints
// atomically.  LibTorch stays behind the pimpls.
#ifndef SERVICES_LEARNER_RUN_SESSION_H_
#define SERVICES_LEARNER_RUN_SESSION_H_

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/policy.h"
#include "common/rollout/env_spec.h"
#include "common/rollout/episode_row.h"
#include "common/rollout/step_record.h"
#include "common/status.h"
#include "services/learner/mappo/mappo_config.h"
#include "services/learner/mappo/rollout.h"
#include "services/learner/qmix/qmix_config.h"

namespace tag::learn {

struct TrainReport {
  int64_t episodes_done = 0, episodes_total = 0;
  int64_t update = 0;
  uint64_t policy_version = 0;
  double reward = 0, coverage = 0;   // means over the update's episodes
  double policy_loss = 0, value_loss = 0, entropy = 0;  // MAPPO's (0 for QMIX)
  struct QmixNumbers {
    double epsilon = 0;  // the exploration of the rollout just learnt from
    double td_loss = 0;
  } qmix;                // QMIX's (0 for MAPPO)
  double env_steps_per_s = 0;        // agent-slots per second, this update
  double seconds_per_episode = 0;
  double rollout_s = 0, update_s = 0;
  double wall_time_s = 0;
};

struct SessionOptions {
  std::string method = "tag-mappo";  // tag-mappo, mlp-mappo or qmix
  std::string scenario = "urban";
  int episodes = 5000;
  uint64_t seed = 0;
  std::string run_dir;
  int checkpoint_every = 10;         // updates
  // Evaluation points: the policy is kept as policies/policy-<episodes>.tagw
  // each time training passes j / snapshots of its episodes (j = 1..snapshots).
  int snapshots = 10;
  int num_envs = 8;                  // environments per iteration (all envsims)
  // Written as config.yaml by a fresh run, followed by the learner's own
  // resolved settings (the session adds them: only it knows them all).
  std::string config_yaml;
};

class LearnerSession {
 public:
  virtual ~LearnerSession() = default;

  virtual int64_t episodes_done() const = 0;
  virtual int64_t update() const = 0;
  virtual bool resumed() const = 0;
  virtual uint64_t policy_version() const = 0;
  virtual PolicyWeights Policy() const = 0;
  // > 0: the coming rollout explores epsilon-greedy on the policy's outputs
  // (QMIX's Q-values); 0: it samples the policy (MAPPO).
  virtual double exploration_epsilon() const { return 0.0; }

  // An iteration's rollout: BeginRollout, then rows t = 0..T of every
  // environment (row T: the bootstrap state), `first_env` = the envsim's
  // first environment index.
  virtual void BeginRollout() = 0;
  virtual void AddRow(int t, int first_env, const rollout::StepRecord& rec) = 0;
  // Learns from the rollout; `rows` are its episodes (in environment order;
  // the session numbers them from episodes_done and stamps method, seed,
  // policy_version and wall time).  Checkpoints when due or done.
  virtual StatusOr<TrainReport> Update(std::vector<rollout::EpisodeRow> rows,
                                       uint64_t behaviour_version, double rollout_s) = 0;
  // Update in two halves, for a caller with other work meanwhile (the
  // learner node starts the next rollout): BeginUpdate returns with the new
  // policy and the episodes recorded; FinishUpdate completes `rep` (the
  // critic's numbers), writes train.csv's row and the checkpoint when due.
  // Between the two only the accessors (episodes_done, update,
  // policy_version, Policy) may be called.  A session with nothing to
  // overlap does it all in BeginUpdate.
  virtual StatusOr<TrainReport> BeginUpdate(std::vector<rollout::EpisodeRow> rows,
                                            uint64_t behaviour_version, double rollout_s) {
    return Update(std::move(rows), behaviour_version, rollout_s);
  }
  virtual Status FinishUpdate(TrainReport* /*rep*/) { return Status::Ok(); }
  // Writes a checkpoint now (a clean shutdown).
  virtual Status Checkpoint() = 0;
  // Ok while the run folder is still this session's: an error once a later
  // learner claimed it (run_fence.h); every write above then fails so.
  virtual Status StillHoldsRunFolder() const = 0;
};

// A session of opt.method (`ppo` for the MAPPO methods, `qmix` for QMIX).
StatusOr<std::unique_ptr<LearnerSession>> OpenSession(const SessionOptions& opt,
                                                      const rollout::EnvSpec& spec,
                                                      const PpoConfig& ppo,
                                                      const QmixConfig& qmix);

// "tag" for tag-mappo, "mlp" for mlp-mappo, error otherwise.
StatusOr<CriticArch> CriticForMethod(const std::string& method);

// Refuses a setting of the other critic than ppo.critic's (it would be ignored).
Status CheckCriticSettings(const PpoConfig& ppo);

class TrainingSession : public LearnerSession {
 public:
  static StatusOr<std::unique_ptr<TrainingSession>> Open(const SessionOptions& opt,
                                                         const rollout::EnvSpec& spec,
                                                         PpoConfig ppo);
  ~TrainingSession() override;

  int64_t episodes_done() const override;
  int64_t update() const override;
  bool resumed() const override;
  uint64_t policy_version() const override;
  PolicyWeights Policy() const override;

  void BeginRollout() override;
  void AddRow(int t, int first_env, const rollout::StepRecord& rec) override;
  StatusOr<TrainReport> Update(std::vector<rollout::EpisodeRow> rows, uint64_t behaviour_version,
                               double rollout_s) override;
  // The critic's epochs go on between the two (MappoLearner::BeginUpdate).
  StatusOr<TrainReport> BeginUpdate(std::vector<rollout::EpisodeRow> rows,
                                    uint64_t behaviour_version, double rollout_s) override;
  Status FinishUpdate(TrainReport* rep) override;
  Status Checkpoint() override;
  Status StillHoldsRunFolder() const override;

 private:
  TrainingSession();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_RUN_SESSION_H_
