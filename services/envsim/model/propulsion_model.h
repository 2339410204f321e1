// Rotary-wing propulsion power versus speed: Y. Zeng, J. Xu and R. Zhang,
// "Energy minimization for wireless communication with rotary-wing UAV",
// IEEE TWC 2019, eq. (12).  Blade profile + induced + parasitic power.
//
//   PropulsionModel p(cfg.propulsion);
//   p.PowerW(0.0);   // hover: P0 + P_i = 168.48 W with the spec's defaults
#ifndef SERVICES_ENVSIM_MODEL_PROPULSION_MODEL_H_
#define SERVICES_ENVSIM_MODEL_PROPULSION_MODEL_H_


namespace tag::envsim {

// The rotary-wing power model's parameters: the scenario's `propulsion:` section.
struct PropulsionConfig {  // Zeng et al. 2019, rotary wing
  double blade_profile_power_w = 79.8563;  // P0
  double induced_power_w = 88.6279;        // P_i
  double tip_speed_mps = 120.0;            // U_tip
  double induced_velocity_mps = 4.03;      // v0
  double fuselage_drag_ratio = 0.6;        // d0
  double air_density_kg_m3 = 1.225;        // rho
  double rotor_solidity = 0.05;            // s
  double rotor_disc_area_m2 = 0.503;       // A
};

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
