// TrainingSession: the learner's side of a training run, shared by the
// in-process Trainer and the distributed LearnerNode.  It owns the MAPPO
// learner, the run folder (config.yaml, metrics.csv, train.csv,
// checkpoints/), resumes from the newest checkpoint, records finished
// episodes, and checkpoints atomically.  LibTorch stays behind the pimpl.
#ifndef SERVICES_LEARNER_SESSION_H_
#define SERVICES_LEARNER_SESSION_H_

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "common/policy.h"
#include "common/status.h"
#include "services/envsim/network_env.h"
#include "services/envsim/run_record.h"
#include "services/learner/mappo_config.h"
#include "services/learner/rollout.h"

namespace tag::learn {

struct TrainReport {
  int64_t episodes_done = 0, episodes_total = 0;
  int64_t update = 0;
  uint64_t policy_version = 0;
  double reward = 0, coverage = 0;   // means over the update's episodes
  double policy_loss = 0, value_loss = 0, entropy = 0;
  double env_steps_per_s = 0;        // agent-slots per second, this update
  double seconds_per_episode = 0;
  double rollout_s = 0, update_s = 0;
  double wall_time_s = 0;
};

struct SessionOptions {
  std::string method = "tag-mappo";  // tag-mappo or mlp-mappo
  std::string scenario = "urban";
  int episodes = 5000;
  uint64_t seed = 0;
  std::string run_dir;
  int checkpoint_every = 10;         // updates
  std::string config_yaml;           // written as config.yaml by a fresh run
};

// "tag" for tag-mappo, "mlp" for mlp-mappo, error otherwise.
StatusOr<std::string> CriticForMethod(const std::string& method);

class TrainingSession {
 public:
  static StatusOr<std::unique_ptr<TrainingSession>> Open(const SessionOptions& opt,
                                                         const envsim::EnvSpec& spec,
                                                         PpoConfig ppo);
  ~TrainingSession();

  int64_t episodes_done() const;
  int64_t update() const;
  bool resumed() const;
  const std::string& critic() const;
  uint64_t policy_version() const;
  PolicyWeights Policy() const;
  // The checkpointed RNG (in-process action sampling draws from it).
  std::mt19937_64& rng();
  double wall_time_s() const;

  // One update on `rollout`, whose episodes are `rows` (in environment
  // order; the session numbers them from episodes_done and stamps method,
  // seed, policy_version and wall time).  Checkpoints when due or done.
  StatusOr<TrainReport> Update(const Rollout& rollout, std::vector<envsim::EpisodeRow> rows,
                               uint64_t behaviour_version, double rollout_s);
  // Writes a checkpoint now (a clean shutdown).
  Status Checkpoint();

 private:
  TrainingSession();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_SESSION_H_
