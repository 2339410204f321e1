#include "services/envsim/model/propulsion_model.h"

#include <cmath>

namespace tag::envsim {

double PropulsionModel::PowerW(double v) const {
  const double v2 = v * v;
  const double u2 = cfg_.tip_speed_mps * cfg_.tip_speed_mps;
  const double v0_2 = cfg_.induced_velocity_mps * cfg_.induced_velocity_mps;
  const double blade = cfg_.blade_profile_power_w * (1.0 + 3.0 * v2 / u2);
  const double induced =
      cfg_.induced_power_w *
      std::sqrt(std::sqrt(1.0 + v2 * v2 / (4.0 * v0_2 * v0_2)) - v2 / (2.0 * v0_2));
  const double parasitic = 0.5 * cfg_.fuselage_drag_ratio * cfg_.air_density_kg_m3 *
                           cfg_.rotor_solidity * cfg_.rotor_disc_area_m2 * v2 * v;
  return blade + induced + parasitic;
}

}  // namespace tag::envsim
