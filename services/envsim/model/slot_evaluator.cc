#include "services/envsim/model/slot_evaluator.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "services/envsim/model/channel_kernel.h"
#include "services/envsim/model/channel_model.h"

namespace tag::envsim {

SlotEvaluator::SlotEvaluator(const SlotEvaluatorParams& params)
    : noise_mw_(ChannelModel(params.channel).NoisePowerMw()),
      bandwidth_hz_(params.channel.channel.bandwidth_hz),
      uav_comm_power_w_(params.uav_comm_power_w),
      gbs_power_w_(params.gbs_power_w),
      reward_(params.reward),
      propulsion_(params.propulsion) {}

double SlotEvaluator::Reward(const SlotMetrics& m, int user_count) const {
  const double ee_n = std::min(m.energy_efficiency_bps_per_w / reward_.ee_norm_bps_per_w, 1.0);
  const double rmin_n = std::min(m.min_rate_bps / reward_.rate_threshold_bps, 1.0);
  // The spec (revised 2026-12-16) and the paper's U = U_QoS - lambda_ho C_ho
  // penalise the raw count; only the QoS terms are normalised.
  const double ho = reward_.handoff_per_user ? static_cast<double>(m.handoffs) / user_count
                                             : static_cast<double>(m.handoffs);
  return reward_.coverage_weight * m.coverage + reward_.energy_efficiency_weight * ee_n +
         reward_.jain_weight * m.jain + reward_.min_rate_weight * rmin_n -
         reward_.handoff_weight * ho;
}

SlotMetrics SlotEvaluator::Evaluate(const Eigen::ArrayXXd& rx, const std::vector<bool>& active,
                                    const std::vector<double>& uav_speed_mps,
                                    const std::vector<int>& prev_serving,
                                    SlotDetail& d) const {
  const int m_count = static_cast<int>(rx.rows());
  const int k_count = static_cast<int>(rx.cols());
  assert(static_cast<int>(active.size()) == k_count && active[0]);
  assert(static_cast<int>(uav_speed_mps.size()) == k_count - 1);

  d.serving.resize(m_count);
  d.sinr.resize(m_count);
  d.rate_bps.resize(m_count);
  d.load.assign(k_count, 0);
  d.uav_fly_power_w.assign(k_count - 1, 0.0);

  d.active.assign(active.begin(), active.end());
  d.scratch.resize(2 * m_count);
  kernel::AssociateMaxRssi(rx.data(), m_count, k_count, d.active.data(), noise_mw_,
                           d.serving.data(), d.sinr.data(), d.scratch.data());
  for (int m = 0; m < m_count; ++m) ++d.load[d.serving[m]];
  kernel::ShannonRates(d.sinr.data(), d.serving.data(), d.load.data(), bandwidth_hz_, m_count,
                       d.rate_bps.data());

  SlotMetrics out;
  double sum = 0, sum_sq = 0;
  int covered = 0;
  for (int m = 0; m < m_count; ++m) {
    const double r = d.rate_bps[m];
    sum += r;
    sum_sq += r * r;
    covered += (r >= reward_.rate_threshold_bps);
  }
  out.sum_rate_bps = sum;
  out.coverage = m_count ? static_cast<double>(covered) / m_count : 0.0;
  out.min_rate_bps = m_count ? d.rate_bps.minCoeff() : 0.0;
  out.jain = (sum * sum) / (m_count * sum_sq + 1e-12);

  if (!prev_serving.empty()) {
    assert(static_cast<int>(prev_serving.size()) == m_count);
    for (int m = 0; m < m_count; ++m) out.handoffs += (d.serving[m] != prev_serving[m]);
  }

  double power = gbs_power_w_;
  for (int k = 1; k < k_count; ++k) {
    if (!active[k]) continue;
    const double fly = propulsion_.PowerW(uav_speed_mps[k - 1]);
    d.uav_fly_power_w[k - 1] = fly;
    power += fly + uav_comm_power_w_;
    ++out.alive_uavs;
  }
  out.total_power_w = power;
  out.energy_efficiency_bps_per_w = sum / power;
  out.reward = Reward(out, m_count);
  return out;
}

}  // namespace tag::envsim
