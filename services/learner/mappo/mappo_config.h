// PpoConfig: the MAPPO hyperparameters (defaults: the paper's Table II), in a
// header without LibTorch so commands can parse and validate them.  The
// commands apply a preset over these first (services/learner/tools/
// training_flags.h; deploy/configs/learner/presets.yaml): tuned by default.
#ifndef SERVICES_LEARNER_MAPPO_MAPPO_CONFIG_H_
#define SERVICES_LEARNER_MAPPO_MAPPO_CONFIG_H_

#include <string>
#include <utility>
#include <vector>

#include "common/config_schema.h"

namespace tag::learn {

// The switches of PpoConfig: values in code, names in YAML, `--ppo key=name`
// and config.yaml (their tables below; Name() gives a value's).
enum class ActorArch { kMlp, kAttention };         // the shared MLP, or masked attention over neighbour slots
enum class CriticArch { kTag, kMlp };                // TA-GAT (TAG-MAPPO) or the MLP critic (MLP-MAPPO)
enum class CriticNeighbours { kAll, kInRange };      // TA-GAT attends to every active node, or within R_comm
enum class CriticPool { kAttention, kMean };         // TA-GAT pools its neighbours by attention, or by the mean
enum class CriticState { kGlobal, kAgentSpecific };  // the MLP critic's input order
enum class UpdateEngine { kEigen, kLibTorch };       // the update's backward passes

template <typename E>
using EnumNames = std::vector<std::pair<E, std::string>>;
const EnumNames<ActorArch>& ActorArchNames();        // mlp, attention (PolicyArch::OfKind's kinds)
const EnumNames<CriticArch>& CriticArchNames();      // tag, mlp
const EnumNames<CriticNeighbours>& CriticNeighboursNames();  // all, in_range
const EnumNames<CriticPool>& CriticPoolNames();      // attention, mean
const EnumNames<CriticState>& CriticStateNames();    // global, agent_specific
const EnumNames<UpdateEngine>& UpdateEngineNames();  // eigen, libtorch
std::string Name(ActorArch v);
std::string Name(CriticArch v);
std::string Name(CriticNeighbours v);
std::string Name(CriticPool v);
std::string Name(CriticState v);
std::string Name(UpdateEngine v);

struct PpoConfig {
  // Set from the method by the session, not a setting of its own (the two
  // could only contradict).
  CriticArch critic = CriticArch::kTag;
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
  ActorArch actor = ActorArch::kMlp;  // mlp (the paper's architecture section) or attention
  bool ego_skip = true;            // TA-GAT fusion [W_self h_k || c]; false: c alone (ablation)
  CriticNeighbours critic_neighbours = CriticNeighbours::kAll;  // V(t)\{k}, or within R_comm
  // The attribution study's critic variants (docs/results/attribution-*):
  // TA-GAT pooling its neighbours by attention or by their plain mean (the
  // same encoders and widths, no W_Q / W_K); the MLP critic's input in the
  // global order or the agent-specific one (mappo/rollout.h), and whether
  // it is normalised by running per-feature statistics before the critic.
  CriticPool critic_pool = CriticPool::kAttention;  // TA-GAT
  CriticState critic_state = CriticState::kGlobal;  // MLP critic
  bool critic_input_norm = false;         // MLP critic: running mean/std of its inputs
  int actor_hidden = 64;
  int critic_hidden = 64;          // both critics; the paper gives no width
  // eigen: the MLP actor's and both critics' losses by hand (nets/eigen_backprop.h),
  // the same maths about 2x faster; libtorch: LibTorch autograd (the attention
  // actor always uses it).
  UpdateEngine engine = UpdateEngine::kEigen;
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
