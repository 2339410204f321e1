// Trainer: TAG-MAPPO, MLP-MAPPO or QMIX trained in-process on a VectorEnv.
//
// Each iteration runs E environments for one episode each with the current
// policy (the Eigen ActorPolicy the actor processes run: sampled for MAPPO,
// epsilon-greedy on the Q-values for QMIX), captures every slot as the
// envsim service does (StepRecord), and hands the rollout to the same
// LearnerSession the distributed learner uses: it updates, records the
// episodes and checkpoints; a run started on a folder with a checkpoint
// resumes with exactly the numbers an uninterrupted run would produce.
#ifndef SERVICES_LEARNER_RUN_TRAINER_H_
#define SERVICES_LEARNER_RUN_TRAINER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/status.h"
#include "services/envsim/env/sim_config.h"
#include "services/learner/mappo/mappo_config.h"
#include "services/learner/qmix/qmix_config.h"
#include "services/learner/run/session.h"

namespace tag::learn {

struct TrainerOptions {
  std::string method = "tag-mappo";  // tag-mappo, mlp-mappo or qmix
  int episodes = 5000;
  int num_envs = 8;                  // E environments per update
  uint64_t seed = 0;
  std::string run_dir;
  int checkpoint_every = 10;         // updates
  int snapshots = 10;                // evaluation points (SessionOptions::snapshots)
  int stop_after_updates = -1;       // >= 0: stop early, as a killed run would (tests)
  // > 0: stop once this many episodes are done, with a checkpoint, on the
  // schedule of `episodes` (a rung of a tuning search; the same command with
  // a later stop, or none, goes on exactly as an uninterrupted run).
  int64_t stop_at_episodes = 0;
};

class Trainer {
 public:
  Trainer(const envsim::SimConfig& sim, const TrainerOptions& opt, const PpoConfig& ppo,
          const QmixConfig& qmix = {});
  ~Trainer();
  Status Run(const std::function<void(const TrainReport&)>& on_update);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_RUN_TRAINER_H_
