#include "services/envsim/model/channel_model.h"

#include <cmath>
#include <numbers>

#include "services/envsim/model/channel_kernel.h"

namespace tag::envsim {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
}  // namespace

ChannelModel::ChannelModel(const ChannelParams& params)
    : ch_(params.channel),
      gbs_tx_dbm_(params.gbs_tx_power_dbm),
      gbs_gain_dbi_(params.gbs_antenna_gain_dbi),
      uav_tx_dbm_(params.uav_tx_power_dbm),
      main_gain_dbi_(params.uav_main_lobe_gain_dbi),
      side_gain_dbi_(params.uav_side_lobe_gain_dbi),
      half_beamwidth_deg_(params.uav_half_beamwidth_deg) {
  const double four_pi_f_over_c = 4.0 * std::numbers::pi * ch_.carrier_hz / ch_.light_speed_mps;
  gbs_pl_d0_db_ = 20.0 * std::log10(four_pi_f_over_c * ch_.gbs_ref_distance_m);
  fspl_const_db_ = 20.0 * std::log10(four_pi_f_over_c);
  const double noise_dbm =
      ch_.noise_psd_dbm_per_hz + 10.0 * std::log10(ch_.bandwidth_hz) + ch_.noise_figure_db;
  noise_mw_ = std::pow(10.0, noise_dbm / 10.0);
  gbs_rx_at_d0_mw_ = std::pow(10.0, (gbs_tx_dbm_ + gbs_gain_dbi_ - gbs_pl_d0_db_) / 10.0) *
                     std::pow(ch_.gbs_ref_distance_m, ch_.gbs_pathloss_exponent);
  fspl_lin_at_1m_ = 1.0 / (four_pi_f_over_c * four_pi_f_over_c);
}

double ChannelModel::GbsPathLossDb(double distance_m) const {
  return gbs_pl_d0_db_ +
         10.0 * ch_.gbs_pathloss_exponent * std::log10(distance_m / ch_.gbs_ref_distance_m);
}

double ChannelModel::LosProbability(double elevation_deg) const {
  return 1.0 / (1.0 + ch_.los_a * std::exp(-ch_.los_b * (elevation_deg - ch_.los_a)));
}

double ChannelModel::AirToGroundPathLossDb(double altitude_m, double distance_m) const {
  const double theta = kRadToDeg * std::asin(altitude_m / distance_m);
  const double p_los = LosProbability(theta);
  return p_los * ch_.eta_los_db + (1.0 - p_los) * ch_.eta_nlos_db + fspl_const_db_ +
         20.0 * std::log10(distance_m);
}

double ChannelModel::UavAntennaGainDbi(double elevation_deg) const {
  const double off_axis_deg = 90.0 - elevation_deg;  // boresight points straight down
  return off_axis_deg <= half_beamwidth_deg_ ? main_gain_dbi_ : side_gain_dbi_;
}

void ChannelModel::ReceivedPowerMw(const NodePositions& nodes, const UserPositions& users,
                                   const Eigen::ArrayXd& gbs_shadow_gain,
                                   Eigen::ArrayXXd& rx) const {
  const int m_count = users.size();
  const int k_count = nodes.size();
  rx.resize(m_count, k_count);
  const kernel::GbsLink gbs{nodes.x_m[0], nodes.y_m[0], nodes.z_m[0], gbs_rx_at_d0_mw_,
                            0.5 * ch_.gbs_pathloss_exponent};
  kernel::GbsReceivedPowerMw(gbs, users.x_m.data(), users.y_m.data(), gbs_shadow_gain.data(),
                             m_count, &rx(0, 0));
  for (int k = 1; k < k_count; ++k) {
    const kernel::UavLink uav{nodes.x_m[k],    nodes.y_m[k],         nodes.z_m[k],
                              ch_.los_a,       ch_.los_b,            ch_.eta_los_db,
                              ch_.eta_nlos_db, uav_tx_dbm_,          main_gain_dbi_,
                              side_gain_dbi_,  half_beamwidth_deg_,  fspl_lin_at_1m_};
    kernel::UavReceivedPowerMw(uav, users.x_m.data(), users.y_m.data(), m_count, &rx(0, k));
  }
}

}  // namespace tag::envsim
