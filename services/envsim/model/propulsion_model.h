// Rotary-wing propulsion power versus speed: Y. Zeng, J. Xu and R. Zhang,
// "Energy minimization for wireless communication with rotary-wing UAV",
// IEEE TWC 2019, eq. (12).  Blade profile + induced + parasitic power.
//
//   PropulsionModel p(cfg.propulsion);
//   p.PowerW(0.0);   // hover: P0 + P_i = 168.48 W with the spec's defaults
#ifndef SERVICES_ENVSIM_MODEL_PROPULSION_MODEL_H_
#define SERVICES_ENVSIM_MODEL_PROPULSION_MODEL_H_

#include "services/envsim/env/sim_config.h"

namespace tag::envsim {

class PropulsionModel {
 public:
  explicit PropulsionModel(const PropulsionConfig& cfg) : cfg_(cfg) {}
  // P_fly(v) in watts for 3D speed v (m/s).
  double PowerW(double speed_mps) const;

 private:
  PropulsionConfig cfg_;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_MODEL_PROPULSION_MODEL_H_
