// Rollout: what one MAPPO update consumes, and RolloutBuilder, which fills it
// from envsim StepRecords (from the in-process VectorEnv or from DDS rollout
// fragments alike).  No LibTorch here.
//
// Sample index (t*E + e)*K + k over T slots, E environments, K agents.
// Critic inputs have T + 1 rows (row T: the state after the last slot).  Both
// critics see the same information (every UAV's kinematics, alive flag and
// load, the GBS load and the user grid, through the flat global state):
//  - TA-GAT ego features: [obs (obs_dim), the flat global state (state_dim),
//    one-hot agent id (K)]; all zero for a failed ego.  Neighbour slots: the
//    GBS and every alive UAV (CriticGraphLayout), masked to all of them
//    (the paper's aggregation over V(t)\{k}) or, with `in_range`, to those
//    within R_comm (the paper's ego graph drawing).
//  - MLP critic input: [every agent's obs (K * obs_dim, zeros for the failed),
//    the flat global state (zero-padded for failed UAVs), one-hot agent id].
//    With `agent_specific` (the agent-specific global state of Yu et al.'s
//    MAPPO) the same numbers in an order relative to agent k: the obs of
//    agents k, k+1, ..., k-1 (mod K), the state's per-UAV blocks in that
//    order, then the rest of the state and the one-hot id as before, so
//    that a weight of the first layer always reads the same role.
#ifndef SERVICES_LEARNER_MAPPO_ROLLOUT_H_
#define SERVICES_LEARNER_MAPPO_ROLLOUT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/rollout/step_record.h"
#include "services/learner/mappo/mappo_config.h"

namespace tag::learn {

struct Rollout {
  int T = 0, E = 0, K = 0;
  int obs_dim = 0, ego_dim = 0, slots = 0, neighbour_dim = 0, flat_dim = 0;
  std::vector<float> obs;          // T*E*K*obs_dim
  std::vector<int64_t> actions;    // T*E*K
  std::vector<float> log_probs;    // T*E*K (behaviour policy)
  std::vector<float> rewards;      // T*E
  std::vector<uint8_t> alive;      // (T+1)*E*K
  std::vector<uint8_t> acted;      // T*E*K: alive and the action came from the policy
  std::vector<float> ego, neighbours, mask;  // (T+1)*E*K * (ego_dim | slots*nd | slots)
  std::vector<float> flat;         // (T+1)*E*K*flat_dim
  void Resize(int T, int E, int K);
};

// Critic input sizes for K agents.
inline int EgoDim(int num_agents, int obs_dim, int state_dim) {
  return obs_dim + state_dim + num_agents;
}
inline int FlatDim(int num_agents, int obs_dim, int state_dim) {
  return num_agents * obs_dim + state_dim + num_agents;
}

// How the critic's inputs are laid out beyond the critic's kind.
struct CriticView {
  bool in_range = false;        // TA-GAT: the mask keeps only the neighbours within R_comm
  bool agent_specific = false;  // MLP: the flat input in the agent's own order (above)
};

class RolloutBuilder {
 public:
  // E is the total over all envsims.
  RolloutBuilder(CriticArch critic, int T, int E, int K, int obs_dim, int state_dim,
                 CriticView view = {});

  // Starts a new rollout (keeps the buffers).
  void Reset();
  // Row t (0..T) for environments [env_offset, env_offset + rec.num_envs).
  // Rows t < T carry actions, log-probs and rewards; row T is the bootstrap.
  void AddRow(int t, int env_offset, const rollout::StepRecord& rec);
  Rollout& rollout() { return r_; }

 private:
  bool tag_;
  CriticView view_;
  int state_dim_;
  Rollout r_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_MAPPO_ROLLOUT_H_
