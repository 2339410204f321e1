// QmixTrainer: the QMIX baseline trained in-process on a VectorEnv, with the
// run folder every method writes (config.yaml, metrics.csv, train.csv,
// checkpoints/, policy.tagw).  Each iteration plays E episodes epsilon-greedy
// with the current agent Q-network (the Eigen MlpPolicy's argmax, as an actor
// would run it), stores them in the replay buffer and takes the configured
// gradient steps.  A run started on a folder with a checkpoint resumes from
// it (networks, optimiser, replay buffer and RNG), continuing the episodes.
#ifndef SERVICES_LEARNER_QMIX_TRAINER_H_
#define SERVICES_LEARNER_QMIX_TRAINER_H_

#include <functional>
#include <memory>

#include "common/status.h"
#include "services/envsim/sim_config.h"
#include "services/learner/qmix_config.h"
#include "services/learner/session.h"
#include "services/learner/trainer.h"

namespace tag::learn {

struct QmixReport {
  TrainReport base;         // episodes, rewards, coverage, timings
  double td_loss = 0, q_tot = 0, epsilon = 0;
  int gradient_steps = 0, replay_episodes = 0;
};

class QmixTrainer {
 public:
  // opt.method must be "qmix".
  QmixTrainer(const envsim::SimConfig& sim, const TrainerOptions& opt, const QmixConfig& qmix);
  ~QmixTrainer();
  Status Run(const std::function<void(const QmixReport&)>& on_iteration);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_QMIX_TRAINER_H_
