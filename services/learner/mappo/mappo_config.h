// PpoConfig: the MAPPO hyperparameters (defaults: the paper's Table II), in a
// header without LibTorch so commands can parse and validate them.  The
// commands apply a preset over these first (services/learner/tools/
// training_flags.h; deploy/configs/learner/presets.yaml): tuned by default.
#ifndef SERVICES_LEARNER_MAPPO_MAPPO_CONFIG_H_
#define SERVICES_LEARNER_MAPPO_MAPPO_CONFIG_H_

#include <string>

#include "common/config_schema.h"

namespace tag::learn {

struct PpoConfig {
  // tag (TA-GAT, TAG-MAPPO) or mlp (MLP-MAPPO): set from the method by the
  // session, not a setting of its own (the two could only contradict).
  std::string critic = "tag";
  double actor_lr = 1e-4;          // paper Table II
  double critic_lr = 5e-4;
  bool anneal_lr = true;           // linearly to 0 over the run's episodes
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
  bool ros = true;                 // Random Observation Shuffling of the critic's slots (TA-GAT)
  bool ros_actor = false;          // ROS of the present neighbour slots of the actor's input
  std::string actor = "mlp";       // mlp (the paper's architecture section) or attention
  bool ego_skip = true;            // TA-GAT fusion [W_self h_k || c]; false: c alone (ablation)
  std::string critic_neighbours = "all";  // all active nodes (V(t)\{k}) or in_range (R_comm)
  // The attribution study's critic variants (docs/results/attribution-*):
  // TA-GAT pooling its neighbours by attention or by their plain mean (the
  // same encoders and widths, no W_Q / W_K); the MLP critic's input in the
  // global order or the agent-specific one (mappo/rollout.h), and whether
  // it is normalised by running per-feature statistics before the critic.
  std::string critic_pool = "attention";  // attention or mean (TA-GAT)
  std::string critic_state = "global";    // global or agent_specific (MLP critic)
  bool critic_input_norm = false;         // MLP critic: running mean/std of its inputs
  int actor_hidden = 64;
  int critic_hidden = 64;          // both critics; the paper gives no width
  // eigen: the MLP actor's and both critics' losses by hand (nets/eigen_backprop.h),
  // the same maths about 2x faster; libtorch: LibTorch autograd (the attention
  // actor always uses it).
  std::string engine = "eigen";
  // eigen engine: 2 runs the actor's and the critic's passes of a minibatch
  // at once on two threads (results identical to 1; the synchronous service's
  // actors and envsim idle during the update).
  int update_threads = 2;
};

ConfigSchema PpoConfigSchema(PpoConfig& cfg);

// The critic with its variant settings, as checkpoints record it:
// "tag", "tag pool=mean", "mlp", "mlp state=agent_specific input_norm", ...
std::string CriticVariant(const PpoConfig& cfg);

// The resolved MAPPO settings as a YAML `ppo:` section (for config.yaml).
std::string PpoConfigYaml(const PpoConfig& cfg);

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_MAPPO_MAPPO_CONFIG_H_
