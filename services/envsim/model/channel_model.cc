#include "services/envsim/model/channel_model.h"

#include <cmath>
#include <numbers>

namespace tag::envsim {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kLn10Over10 = std::numbers::ln10 / 10.0;  // 10^(x/10) = exp(x * this)
}  // namespace

ChannelModel::ChannelModel(const SimConfig& cfg)
    : ch_(cfg.channel),
      gbs_tx_dbm_(cfg.gbs.tx_power_dbm),
      gbs_gain_dbi_(cfg.gbs.antenna_gain_dbi),
      uav_tx_dbm_(cfg.uav.tx_power_dbm),
      main_gain_dbi_(cfg.uav.main_lobe_gain_dbi),
      side_gain_dbi_(cfg.uav.side_lobe_gain_dbi),
      half_beamwidth_deg_(cfg.uav.half_beamwidth_deg) {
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
  const double* ux = users.x_m.data();
  const double* uy = users.y_m.data();

  // GBS (node 0): P_rx = P_tx + G - PL(d0) - 10 kappa log10(d/d0) - chi, in
  // linear form C * d^-kappa * 10^(-chi/10), with d^-kappa = exp(-kappa/2 ln d^2).
  {
    const double gx = nodes.x_m[0], gy = nodes.y_m[0], gz = nodes.z_m[0];
    const double half_kappa = 0.5 * ch_.gbs_pathloss_exponent;
    double* out = &rx(0, 0);
    const double* shadow = gbs_shadow_gain.data();
    for (int m = 0; m < m_count; ++m) {
      const double dx = ux[m] - gx, dy = uy[m] - gy;
      const double d2 = dx * dx + dy * dy + gz * gz;
      out[m] = gbs_rx_at_d0_mw_ * shadow[m] * std::exp(-half_kappa * std::log(d2));
    }
  }
  // UAVs: P_rx = P_tx + G(phi) - [P_LoS eta_LoS + (1 - P_LoS) eta_NLoS] - FSPL(d),
  // with FSPL in linear form (c / 4 pi f)^2 / d^2.
  const double off_axis_limit = half_beamwidth_deg_;
  for (int k = 1; k < k_count; ++k) {
    const double kx = nodes.x_m[k], ky = nodes.y_m[k], kz = nodes.z_m[k];
    double* out = &rx(0, k);
    for (int m = 0; m < m_count; ++m) {
      const double dx = ux[m] - kx, dy = uy[m] - ky;
      const double d2 = dx * dx + dy * dy + kz * kz;
      const double d = std::sqrt(d2);
      const double theta_deg = kRadToDeg * std::asin(kz / d);
      const double p_los =
          1.0 / (1.0 + ch_.los_a * std::exp(-ch_.los_b * (theta_deg - ch_.los_a)));
      const double excess_db = p_los * ch_.eta_los_db + (1.0 - p_los) * ch_.eta_nlos_db;
      const double gain_dbi =
          (90.0 - theta_deg) <= off_axis_limit ? main_gain_dbi_ : side_gain_dbi_;
      out[m] = std::exp(kLn10Over10 * (uav_tx_dbm_ + gain_dbi - excess_db)) *
               (fspl_lin_at_1m_ / d2);
    }
  }
}

}  // namespace tag::envsim
