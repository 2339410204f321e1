// ChannelModel: received power from every serving node to every user.
//
// Sources: the GBS link is log-distance path loss with log-normal shadowing;
// the UAV link is Al-Hourani et al., "Optimal LAP altitude for maximum
// coverage", IEEE WCL 2014 (elevation-dependent LoS probability, mean excess
// loss on top of free space), with a flat-top directional antenna pointing
// straight down.  Formulas and defaults: docs/model.md, "Channel".
//
// Node index 0 is the GBS, 1..K_U the UAVs (the spec's numbering).  Powers are
// computed in linear milliwatts; PL = P_tx + G - P_rx holds in dB.
//
//   ChannelModel ch(cfg);
//   ch.ReceivedPowerMw(nodes, users, shadow_gain, rx);  // rx(m, k): user m, node k
#ifndef SERVICES_ENVSIM_MODEL_CHANNEL_MODEL_H_
#define SERVICES_ENVSIM_MODEL_CHANNEL_MODEL_H_

#include <Eigen/Core>


namespace tag::envsim {

// The channel's parameters: the scenario's `channel:` section.
struct ChannelConfig {
  double carrier_hz = 2.0e9;
  double light_speed_mps = 3.0e8;
  double bandwidth_hz = 20.0e6;
  double noise_psd_dbm_per_hz = -174.0;
  double noise_figure_db = 7.0;
  double gbs_ref_distance_m = 1.0;      // d0
  double gbs_pathloss_exponent = 3.5;   // kappa
  double gbs_shadowing_std_db = 8.0;    // sigma of chi, drawn once per user per episode
  double los_a = 12.08;                 // Al-Hourani a
  double los_b = 0.11;                  // Al-Hourani b
  double eta_los_db = 1.6;
  double eta_nlos_db = 23.0;
};

// What the channel model reads: the channel, and the transmitters' powers
// and antennas (env/sim_config.h composes it from the scenario).
struct ChannelParams {
  ChannelConfig channel;
  double gbs_tx_power_dbm = 0, gbs_antenna_gain_dbi = 0;
  double uav_tx_power_dbm = 0, uav_main_lobe_gain_dbi = 0, uav_side_lobe_gain_dbi = 0;
  double uav_half_beamwidth_deg = 0;  // Theta_B
};

// The serving nodes of one slot: index 0 the GBS, 1..K_U the UAVs.
struct NodePositions {
  Eigen::ArrayXd x_m, y_m, z_m;  // size K_U + 1
  int size() const { return static_cast<int>(x_m.size()); }
};

// Ground users (height 0).
struct UserPositions {
  Eigen::ArrayXd x_m, y_m;  // size M
  int size() const { return static_cast<int>(x_m.size()); }
};

class ChannelModel {
 public:
  explicit ChannelModel(const ChannelParams& params);

  // GBS-to-user path loss (dB) at 3D distance d_m, without shadowing.
  double GbsPathLossDb(double distance_m) const;
  // Al-Hourani LoS probability at elevation angle theta (degrees).
  double LosProbability(double elevation_deg) const;
  // Mean UAV-to-user path loss (dB) for UAV altitude z_m and 3D distance d_m.
  double AirToGroundPathLossDb(double altitude_m, double distance_m) const;
  // Flat-top antenna gain (dBi) for a user seen at elevation theta (degrees).
  double UavAntennaGainDbi(double elevation_deg) const;
  // Thermal noise over the band, with the receiver noise figure (mW).
  double NoisePowerMw() const { return noise_mw_; }

  // rx(m, k) = received power (mW) of user m from node k, for every node
  // (failed ones too: the caller masks them).  `gbs_shadow_gain` holds
  // 10^(-chi_m / 10) per user (all ones without shadowing).
  void ReceivedPowerMw(const NodePositions& nodes, const UserPositions& users,
                       const Eigen::ArrayXd& gbs_shadow_gain, Eigen::ArrayXXd& rx) const;

 private:
  ChannelConfig ch_;
  double gbs_tx_dbm_, gbs_gain_dbi_, uav_tx_dbm_, main_gain_dbi_, side_gain_dbi_;
  double half_beamwidth_deg_;
  double gbs_pl_d0_db_;    // PL(d0) = 20 log10(4 pi d0 f / c)
  double fspl_const_db_;   // 20 log10(4 pi f / c)
  double noise_mw_;
  // Linear-domain constants of the hot loop.
  double gbs_rx_at_d0_mw_;    // 10^((P_tx + G - PL(d0)) / 10) * d0^kappa
  double fspl_lin_at_1m_;     // (c / (4 pi f))^2
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_MODEL_CHANNEL_MODEL_H_
