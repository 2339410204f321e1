// The shapes the simulator and the learner agree on: what an environment
// gives (observation, global state, the critic's neighbour graph) and takes
// (one of kNumActions actions an agent).  The simulator fills these layouts
// (services/envsim/env/network_env.h), the learner reads them
// (services/learner/mappo/rollout.h); neither includes the other.
#ifndef COMMON_ROLLOUT_ENV_SPEC_H_
#define COMMON_ROLLOUT_ENV_SPEC_H_

#include "common/agent_interface.h"

namespace tag::rollout {

// Shapes of what the environment gives and takes.
struct EnvSpec {
  int num_agents = 0;     // K_U
  int num_users = 0;      // M
  int num_actions = kNumActions;
  int obs_dim = 0;        // local observation, see ObservationLayout (common/agent_interface.h)
  int state_dim = 0;      // flat global state, see GlobalStateLayout
  int episode_slots = 0;  // T
};

// The shapes of a scenario of K_U UAVs, M users and T slots an episode.
inline EnvSpec MakeEnvSpec(int num_agents, int num_users, int episode_slots);

// Global state layout: per UAV [x/L, y/L, (z - H_min)/(H_max - H_min),
// v/V_max (3), alive, load share] (8 each; all zeros for a failed UAV: the
// zero padding of an MLP critic), the GBS load share (1), then a 10 x 10 grid
// of user counts / M over the area (100), row-major in y.
struct GlobalStateLayout {
  static constexpr int kPerUav = 8;
  static constexpr int kGridSide = 10;
  static int Size(int num_agents) { return kPerUav * num_agents + 1 + kGridSide * kGridSide; }
};

// Neighbour slots of agent k's ego-centric graph for a graph critic (paper
// section V-B): K_U slots, the GBS first (always present), then the other
// UAVs by index, each [dp / 1000 (3), v / V_max (3), load share, is_gbs,
// served-centroid offset from the ego / 1000 (2), within R_comm of the ego
// (1; the GBS reaches every UAV)]; the mask is 1 where the slot is an active
// node (the GBS, or an alive UAV, at any distance: the learner may narrow it
// to the in-range ones).  Absent slots are all zeros; a failed ego has an
// all-zero mask.  The ego's own features (its observation and the global
// state) are the learner's to assemble.
struct CriticGraphLayout {
  static constexpr int kNeighbourDim = 11;
  static constexpr int kInRange = 10;  // feature index of the R_comm flag
  static int Slots(int num_agents) { return num_agents; }
};

inline EnvSpec MakeEnvSpec(int num_agents, int num_users, int episode_slots) {
  EnvSpec spec;
  spec.num_agents = num_agents;
  spec.num_users = num_users;
  spec.obs_dim = ObservationLayout::Size(num_agents);
  spec.state_dim = GlobalStateLayout::Size(num_agents);
  spec.episode_slots = episode_slots;
  return spec;
}

}  // namespace tag::rollout

#endif  // COMMON_ROLLOUT_ENV_SPEC_H_
