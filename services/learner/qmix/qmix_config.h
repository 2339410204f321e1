// QmixConfig: the QMIX baseline's hyperparameters (Rashid et al. 2018; the
// paper gives none), in a header without LibTorch so commands can parse them.
#ifndef SERVICES_LEARNER_QMIX_QMIX_CONFIG_H_
#define SERVICES_LEARNER_QMIX_QMIX_CONFIG_H_

#include <string>

#include "common/config_schema.h"

namespace tag::learn {

struct QmixConfig {
  int agent_hidden = 64;          // agent Q-network obs -> 64 -> 64 -> 11 (tanh), as the actor
  int mixer_embed = 32;           // mixing-network width
  int hypernet_hidden = 64;       // hypernetwork of the last mixing bias
  double lr = 5e-4;
  double gamma = 0.99;
  double max_grad_norm = 10.0;
  int batch_size = 256;           // transitions per gradient step
  int gradient_steps = 100;       // per iteration of E episodes (40: no learning in 400)
  int replay_episodes = 64;       // replay buffer capacity, in episodes
  int warmup_episodes = 16;       // no gradient step before the buffer holds these
  double epsilon_start = 1.0;     // epsilon-greedy exploration, annealed linearly
  double epsilon_end = 0.05;
  double epsilon_anneal_share = 0.4;  // share of the run's episodes over which it anneals
  double target_tau = 0.01;       // Polyak step of the target networks per gradient step
  bool double_q = true;           // online argmax, target evaluation (van Hasselt)
};

ConfigSchema QmixConfigSchema(QmixConfig& cfg);

// The resolved settings as a YAML `qmix:` section (for config.yaml).
std::string QmixConfigYaml(const QmixConfig& cfg);

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_QMIX_QMIX_CONFIG_H_
