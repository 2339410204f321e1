// UavNetworkEnv: the 3D aerial-ground network of the paper as an environment.
//
// One GBS (node 0) and K_U UAV base stations (nodes 1..K_U; agent k is node
// k + 1) serve M moving ground users.  Each Step is one slot: alive UAVs move
// by their actions (a failure due at slot t happened as slot t began), users move, then
// association, SINR, rates, metrics and the shared reward are computed.
// Everything random comes from streams derived from the Reset seed, so a seed
// fixes the trajectory bit for bit.
//
//   UavNetworkEnv env(cfg);
//   env.Reset(/*seed=*/7, MobilityPhase::kStandard);
//   while (!env.IsDone()) {
//     env.Observations(obs.data());              // K_U x obs_dim floats
//     StepResult r = env.Step(actions);           // actions: one per agent
//   }
#ifndef SERVICES_ENVSIM_ENV_NETWORK_ENV_H_
#define SERVICES_ENVSIM_ENV_NETWORK_ENV_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "common/rollout/env_spec.h"
#include "services/envsim/env/sim_config.h"
#include "services/envsim/model/channel_model.h"
#include "services/envsim/model/random.h"
#include "services/envsim/model/slot_evaluator.h"
#include "services/envsim/model/uav_kinematics.h"
#include "services/envsim/model/user_mobility.h"

namespace tag::envsim {

// rollout::EnvSpec, rollout::GlobalStateLayout and rollout::CriticGraphLayout: the rollout contract's
// shapes (common/rollout/env_spec.h); the local observation's layout:
// ObservationLayout (common/agent_interface.h).

struct StepResult {
  SlotMetrics metrics;
  int slot = 0;          // index of the slot just simulated
  int separations = 0;   // safety push-apart events in this slot
  double mean_uav_distance_m = 0;  // distance flown in this slot, mean over the K_U UAVs
  bool done = false;
};

class UavNetworkEnv {
 public:
  explicit UavNetworkEnv(const SimConfig& cfg);

  const rollout::EnvSpec& spec() const { return spec_; }
  const SimConfig& config() const { return cfg_; }

  // Starts an episode; draws users, UAV take-off points, shadowing and the
  // episode's failure plan from `seed`.
  void Reset(uint64_t seed, MobilityPhase phase = MobilityPhase::kStandard);
  // One slot.  `actions[k]` is agent k's action; ignored for failed UAVs.
  StepResult Step(const std::vector<int>& actions);
  bool IsDone() const { return slot_ >= cfg_.episode.slots; }
  int slot() const { return slot_; }

  // Fails agent k (0-based) from now on: it stops serving, interfering and
  // moving until the episode ends (or the failure plan brings it back).
  // Used for liveliness loss; idempotent.
  void FailUav(int agent);
  // Brings a failed agent back from now on, where it stopped (as the failure
  // plan's recover_after_slots does): a restarted actor in the service.  A
  // UAV grounded for the episode (uav.active_min) stays grounded.
  void RecoverUav(int agent);
  bool UavAlive(int agent) const { return uavs_[agent].alive; }
  // The UAVs flying this episode (uav.active_min: a size drawn per episode;
  // the others grounded from slot 0).
  int active_fleet() const { return active_fleet_; }
  int AliveCount() const;

  // Local observation of agent k (obs_dim floats; all zeros if failed).
  void Observation(int agent, float* out) const;
  // All agents' observations, agent-major (K_U x obs_dim).
  void Observations(float* out) const;
  // Flat global state for centralised critics (state_dim floats).
  void GlobalState(float* out) const;
  // Agent k's neighbour slots and mask (rollout::CriticGraphLayout): slots x 10 and
  // slots floats.
  void CriticNeighbours(int agent, float* neighbours, float* mask) const;

  const std::vector<UavState>& uavs() const { return uavs_; }
  const UserPositions& users() const { return mobility_.positions(); }
  // Each user's serving node in the last slot stepped (0: the GBS, k: UAV k).
  const std::vector<int>& serving_nodes() const { return prev_serving_; }
  const UserMobility& mobility() const { return mobility_; }
  const SlotDetail& detail() const { return detail_; }  // of the last slot (or Reset)
  const SlotMetrics& last_metrics() const { return last_metrics_; }
  const UavKinematics& kinematics() const { return kinematics_; }
  // The failures planned for this episode, by slot: where `agent` is -1 it
  // is drawn as the slot begins; `recover_slot` -1: it does not come back.
  struct PlannedFailure {
    int slot = -1;
    int agent = -1;
    int recover_slot = -1;
    bool happened = false;
  };
  const std::vector<PlannedFailure>& failure_plan() const { return failures_; }
  // The first planned failure's agent and slot, or -1 / -1.
  int planned_failure_agent() const { return failures_.empty() ? -1 : failures_.front().agent; }
  int planned_failure_slot() const { return failures_.empty() ? -1 : failures_.front().slot; }

 private:
  void Associate(bool count_handoffs);
  // The 10 x 10 grid of user counts / M over the area (rollout::GlobalStateLayout).
  void UserGrid(float* out) const;
  void GroundUnusedUavs(uint64_t seed);  // uav.active_min
  void PlanFailure();
  void ApplyDueFailure();  // and the recoveries due

  SimConfig cfg_;
  rollout::EnvSpec spec_;
  ChannelModel channel_;
  SlotEvaluator evaluator_;
  UavKinematics kinematics_;
  UserMobility mobility_;
  Rng init_rng_, user_rng_, uav_rng_, fail_rng_;

  std::vector<UavState> uavs_;
  int slot_ = 0;
  std::vector<PlannedFailure> failures_;
  std::vector<bool> failed_this_episode_;  // a UAV fails at most once an episode
  std::vector<bool> grounded_;             // not flying this episode (uav.active_min)
  int active_fleet_ = 0;
  Eigen::ArrayXd gbs_shadow_gain_;
  // Per-slot work buffers, reused.
  NodePositions nodes_;
  Eigen::ArrayXXd rx_mw_;
  std::vector<bool> active_;
  std::vector<double> speeds_;
  std::vector<int> prev_serving_;
  std::vector<Eigen::Vector3d> start_pos_m_;  // UAV positions as a slot began
  SlotDetail detail_;
  SlotMetrics last_metrics_;
  // Per node, the sums of its served users' coordinates in user order (the
  // served centroids of the observations and the critic's neighbour slots),
  // made once per association instead of once per agent.
  std::vector<double> served_sum_x_m_, served_sum_y_m_;
  // grid_share_[c] = 1/M added c times in float, as the grid's cells were
  // once accumulated one user at a time: counting, then looking up, gives
  // the same floats without a branch per user.
  std::vector<float> grid_share_;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_ENV_NETWORK_ENV_H_
