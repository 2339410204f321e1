// UavKinematics: the 11 discrete actions and the motion of the UAVs.
//
// Action a gives a target velocity (m/s); the velocity follows it with inertia
// beta and mechanical noise, v' = beta v + (1 - beta) v_target + eps, is scaled
// down to V_max, then p += v dt is clamped into the area and the altitude
// corridor (a clamped axis has its velocity zeroed).  Alive UAVs closer than
// d_safe are then pushed apart symmetrically to exactly d_safe.
//
// Action indices: 0 hover; 1/2 +x/-x slow; 3/4 +y/-y slow; 5/6 +x/-x fast;
// 7/8 +y/-y fast; 9/10 +z/-z.
#ifndef SERVICES_ENVSIM_MODEL_UAV_KINEMATICS_H_
#define SERVICES_ENVSIM_MODEL_UAV_KINEMATICS_H_

#include <Eigen/Core>
#include <array>
#include <vector>

#include "common/agent_interface.h"
#include "services/envsim/model/random.h"

namespace tag::envsim {

// What the kinematics read (env/sim_config.h composes it from the
// scenario's uav, action, episode and area sections).
struct KinematicsParams {
  double inertia = 0;                  // beta
  double velocity_noise_std_mps = 0;
  double max_speed_mps = 0;            // V_max
  double slot_s = 0;                   // dt
  double area_size_m = 0;
  double min_altitude_m = 0, max_altitude_m = 0;  // H_min, H_max
  double safety_distance_m = 0;        // d_safe
  double slow_speed_mps = 0, fast_speed_mps = 0, vertical_speed_mps = 0;  // the actions
};

struct UavState {
  Eigen::Vector3d pos_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d vel_mps = Eigen::Vector3d::Zero();
  bool alive = true;
};

class UavKinematics {
 public:
  explicit UavKinematics(const KinematicsParams& params);

  // Target velocity (m/s) of action `a` in [0, kNumActions).
  const Eigen::Vector3d& TargetVelocity(int a) const { return targets_[a]; }

  // Moves every alive UAV by its action (noise from `rng`), clamps, then
  // separates close pairs.  Returns the number of push-apart events.
  int Move(std::vector<UavState>& uavs, const std::vector<int>& actions, Rng& rng) const;

  // Noise-free velocity and position after action `a` (for planners).
  void Predict(const UavState& uav, int a, Eigen::Vector3d* pos, Eigen::Vector3d* vel) const;

  // Clamps into the area and corridor, zeroing the clamped velocity axes.
  void Clamp(UavState& uav) const;
  // Pushes alive pairs closer than d_safe apart; returns the number of events.
  int Separate(std::vector<UavState>& uavs) const;

 private:
  std::array<Eigen::Vector3d, kNumActions> targets_;
  double inertia_, noise_std_, v_max_, slot_s_, size_m_, z_min_, z_max_, d_safe_;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_MODEL_UAV_KINEMATICS_H_
