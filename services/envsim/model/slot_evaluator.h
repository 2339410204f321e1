// SlotEvaluator: association, SINR, rates, metrics and reward of one slot.
//
// Given the received powers rx(m, k) of ChannelModel, the active set V(t)
// (the GBS and the alive UAVs: a failed UAV neither serves nor interferes) and
// the UAVs' speeds, it computes, as docs/model.md says:
// Max-RSSI association (ties to the lowest node index), SINR in linear mW with
// every other active node interfering, rate R_m = B / N_k log2(1 + SINR),
// R_sum, coverage, R_min, Jain's index, handoffs against the previous
// association, propulsion and total power, energy efficiency and the reward U.
#ifndef SERVICES_ENVSIM_MODEL_SLOT_EVALUATOR_H_
#define SERVICES_ENVSIM_MODEL_SLOT_EVALUATOR_H_

#include <Eigen/Core>
#include <vector>

#include "services/envsim/model/channel_model.h"
#include "services/envsim/model/propulsion_model.h"

namespace tag::envsim {

// The reward's weights and norms: the scenario's `reward:` section.
struct RewardConfig {
  double coverage_weight = 3.5;
  double energy_efficiency_weight = 0.1;
  double jain_weight = 0.5;
  double min_rate_weight = 0.5;
  double handoff_weight = 0.1;             // times the raw handoff count C_ho (spec, revised)
  bool handoff_per_user = false;           // the first spec's C_ho / M, kept for ablations
  double rate_threshold_bps = 1.0e6;       // R_th for coverage and Rmin_n
  double ee_norm_bps_per_w = 2.0e6;        // EE_n = min(E_ee / this, 1)
};

// What the slot evaluator reads (env/sim_config.h composes it).
struct SlotEvaluatorParams {
  ChannelParams channel;  // the band and the receiver's noise
  double uav_comm_power_w = 0;  // P_comm
  double gbs_power_w = 0;       // P_GBS
  RewardConfig reward;
  PropulsionConfig propulsion;
};

// The metrics of one slot (units in the names).
struct SlotMetrics {
  double sum_rate_bps = 0;
  double coverage = 0;            // share of users with R_m >= R_th
  double min_rate_bps = 0;
  double jain = 0;
  int handoffs = 0;
  double total_power_w = 0;
  double energy_efficiency_bps_per_w = 0;
  double reward = 0;
  int alive_uavs = 0;
};

// Per-user and per-node detail of one slot (reused between slots).
struct SlotDetail {
  std::vector<int> serving;          // node index per user
  Eigen::ArrayXd sinr;               // linear, per user
  Eigen::ArrayXd rate_bps;           // per user
  std::vector<int> load;             // users per node, GBS first
  std::vector<double> uav_fly_power_w;  // per UAV, 0 if failed
  std::vector<unsigned char> active;    // work buffers
  std::vector<double> scratch;
};

class SlotEvaluator {
 public:
  explicit SlotEvaluator(const SlotEvaluatorParams& params);

  // `active[k]` for k = 0..K_U (active[0], the GBS, must be true);
  // `uav_speed_mps[k-1]` is UAV k's 3D speed; `prev_serving` is empty in an
  // episode's first slot (no handoffs counted) or holds the last association.
  SlotMetrics Evaluate(const Eigen::ArrayXXd& rx_mw, const std::vector<bool>& active,
                       const std::vector<double>& uav_speed_mps,
                       const std::vector<int>& prev_serving, SlotDetail& detail) const;

  // U = w_cov C + w_ee EE_n + w_j J + w_min Rmin_n - w_ho HO_n.
  double Reward(const SlotMetrics& m, int user_count) const;

  const PropulsionModel& propulsion() const { return propulsion_; }

 private:
  double noise_mw_;
  double bandwidth_hz_;
  double uav_comm_power_w_, gbs_power_w_;
  RewardConfig reward_;
  PropulsionModel propulsion_;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_MODEL_SLOT_EVALUATOR_H_
