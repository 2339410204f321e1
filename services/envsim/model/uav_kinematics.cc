#include "services/envsim/model/uav_kinematics.h"

#include <cassert>

namespace tag::envsim {

UavKinematics::UavKinematics(const KinematicsParams& params)
    : inertia_(params.inertia),
      noise_std_(params.velocity_noise_std_mps),
      v_max_(params.max_speed_mps),
      slot_s_(params.slot_s),
      size_m_(params.area_size_m),
      z_min_(params.min_altitude_m),
      z_max_(params.max_altitude_m),
      d_safe_(params.safety_distance_m) {
  const double s = params.slow_speed_mps, f = params.fast_speed_mps, z = params.vertical_speed_mps;
  targets_ = {Eigen::Vector3d(0, 0, 0),  Eigen::Vector3d(s, 0, 0),  Eigen::Vector3d(-s, 0, 0),
              Eigen::Vector3d(0, s, 0),  Eigen::Vector3d(0, -s, 0), Eigen::Vector3d(f, 0, 0),
              Eigen::Vector3d(-f, 0, 0), Eigen::Vector3d(0, f, 0),  Eigen::Vector3d(0, -f, 0),
              Eigen::Vector3d(0, 0, z),  Eigen::Vector3d(0, 0, -z)};
}

void UavKinematics::Clamp(UavState& u) const {
  const double lo[3] = {0.0, 0.0, z_min_};
  const double hi[3] = {size_m_, size_m_, z_max_};
  for (int i = 0; i < 3; ++i) {
    if (u.pos_m[i] < lo[i]) {
      u.pos_m[i] = lo[i];
      u.vel_mps[i] = 0.0;
    } else if (u.pos_m[i] > hi[i]) {
      u.pos_m[i] = hi[i];
      u.vel_mps[i] = 0.0;
    }
  }
}

int UavKinematics::Separate(std::vector<UavState>& uavs) const {
  int events = 0;
  const int n = static_cast<int>(uavs.size());
  for (int i = 0; i < n; ++i) {
    if (!uavs[i].alive) continue;
    for (int j = i + 1; j < n; ++j) {
      if (!uavs[j].alive) continue;
      Eigen::Vector3d sep = uavs[i].pos_m - uavs[j].pos_m;
      const double d = sep.norm();
      if (d >= d_safe_) continue;
      // Coincident UAVs have no separation direction: use +x.
      const Eigen::Vector3d dir = d > 0 ? Eigen::Vector3d(sep / d) : Eigen::Vector3d::UnitX();
      const Eigen::Vector3d mid = 0.5 * (uavs[i].pos_m + uavs[j].pos_m);
      uavs[i].pos_m = mid + 0.5 * d_safe_ * dir;
      uavs[j].pos_m = mid - 0.5 * d_safe_ * dir;
      Clamp(uavs[i]);  // a push never leaves the area; at a wall it may end short of d_safe
      Clamp(uavs[j]);
      ++events;
    }
  }
  return events;
}

void UavKinematics::Predict(const UavState& u, int a, Eigen::Vector3d* pos,
                            Eigen::Vector3d* vel) const {
  UavState next = u;
  next.vel_mps = inertia_ * u.vel_mps + (1.0 - inertia_) * targets_[a];
  const double speed = next.vel_mps.norm();
  if (speed > v_max_) next.vel_mps *= v_max_ / speed;
  next.pos_m += next.vel_mps * slot_s_;
  Clamp(next);
  *pos = next.pos_m;
  *vel = next.vel_mps;
}

int UavKinematics::Move(std::vector<UavState>& uavs, const std::vector<int>& actions,
                        Rng& rng) const {
  assert(actions.size() == uavs.size());
  NormalSampler sampler;
  const double* z = sampler.Draw(rng, 3 * static_cast<int>(uavs.size()));
  for (size_t k = 0; k < uavs.size(); ++k) {
    UavState& u = uavs[k];
    if (!u.alive) continue;  // a failed UAV ceases all locomotion
    const int a = actions[k];
    assert(a >= 0 && a < kNumActions);
    const Eigen::Vector3d eps = noise_std_ * Eigen::Vector3d(z[3 * k], z[3 * k + 1], z[3 * k + 2]);
    u.vel_mps = inertia_ * u.vel_mps + (1.0 - inertia_) * targets_[a] + eps;
    const double speed = u.vel_mps.norm();
    if (speed > v_max_) u.vel_mps *= v_max_ / speed;
    u.pos_m += u.vel_mps * slot_s_;
    Clamp(u);
  }
  return Separate(uavs);
}

}  // namespace tag::envsim
