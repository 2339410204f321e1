// Trainer: TAG-MAPPO (or MLP-MAPPO) trained in-process on a VectorEnv.
//
// Each iteration runs E environments for one episode each with the current
// policy (the Eigen MlpPolicy the actor processes run), updates once, and
// records every episode in metrics.csv and the update in train.csv.
// Checkpoints (networks, optimisers, value normaliser, RNG, counters) are
// written atomically every `checkpoint_every` updates and at the end; a run
// started on a folder with a checkpoint resumes from the newest one and
// continues with exactly the numbers an uninterrupted run would produce.
// LibTorch stays behind this header's pimpl.
#ifndef SERVICES_LEARNER_TRAINER_H_
#define SERVICES_LEARNER_TRAINER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/status.h"
#include "services/envsim/run_record.h"
#include "services/envsim/sim_config.h"
#include "services/learner/mappo_config.h"

namespace tag::learn {

struct TrainerOptions {
  std::string method = "tag-mappo";  // tag-mappo or mlp-mappo (sets the critic)
  int episodes = 5000;
  int num_envs = 8;                  // E environments per update
  uint64_t seed = 0;
  std::string run_dir;
  int checkpoint_every = 10;         // updates
  int stop_after_updates = -1;       // >= 0: stop early, as a killed run would (tests)
};

struct TrainReport {
  int64_t episodes_done = 0, episodes_total = 0;
  int64_t update = 0;
  uint64_t policy_version = 0;
  double reward = 0, coverage = 0;   // means over the update's episodes
  double policy_loss = 0, value_loss = 0, entropy = 0;
  double env_steps_per_s = 0;        // agent-slots per second, this update
  double seconds_per_episode = 0;
  double rollout_s = 0, update_s = 0;  // this update's two phases
  double wall_time_s = 0;
  bool resumed = false;              // the first report after a resume
};

class Trainer {
 public:
  Trainer(const envsim::SimConfig& sim, const TrainerOptions& opt, const PpoConfig& ppo);
  ~Trainer();
  Status Run(const std::function<void(const TrainReport&)>& on_update);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_TRAINER_H_
