// PpoConfig: the MAPPO hyperparameters (defaults: the paper's Table II), in a
// header without LibTorch so commands can parse and validate them.
#ifndef SERVICES_LEARNER_MAPPO_CONFIG_H_
#define SERVICES_LEARNER_MAPPO_CONFIG_H_

#include <string>

#include "common/config_schema.h"

namespace tag::learn {

struct PpoConfig {
  std::string critic = "tag";      // tag (TA-GAT, TAG-MAPPO) or mlp (MLP-MAPPO)
  double actor_lr = 1e-4;          // paper Table II
  double critic_lr = 5e-4;
  bool anneal_lr = true;           // linearly to 0 over total_episodes
  int epochs = 10;
  int minibatch = 256;
  double clip = 0.2;
  double entropy_start = 0.10;     // annealed linearly to entropy_end
  double entropy_end = 0.01;
  double huber_delta = 2.0;
  double gamma = 0.99;
  double gae_lambda = 0.95;
  double max_grad_norm = 10.0;
  bool value_norm = true;
  bool ros = true;                 // Random Observation Shuffling (TA-GAT only)
  int actor_hidden = 64;
  int critic_hidden = 32;          // the paper gives no width; 32 meets the speed target
  int total_episodes = 5000;       // the annealing horizon
};

ConfigSchema PpoConfigSchema(PpoConfig& cfg);

// The resolved MAPPO settings as a YAML `ppo:` section (for config.yaml).
std::string PpoConfigYaml(const PpoConfig& cfg);

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_MAPPO_CONFIG_H_
