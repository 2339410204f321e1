#include "services/envsim/model/slot_evaluator.h"

#include <gtest/gtest.h>

#include <cmath>

#include "services/envsim/model/channel_model.h"
#include "services/envsim/env/sim_config.h"

namespace tag::envsim {
namespace {

class SlotEvaluatorTest : public ::testing::Test {
 protected:
  SimConfig cfg_ = *ScenarioPreset("urban");
  SlotEvaluator eval_{SlotEvaluatorParamsOf(cfg_)};
  double noise_ = ChannelModel(ChannelParamsOf(cfg_)).NoisePowerMw();
  SlotDetail d_;
};

TEST_F(SlotEvaluatorTest, FailedUavNeitherServesNorInterferes) {
  // 1 user, GBS + 2 UAVs; UAV 1 is the strongest but failed.
  Eigen::ArrayXXd rx(1, 3);
  rx << 1e-8, 1e-6, 1e-7;
  const SlotMetrics alive = eval_.Evaluate(rx, {true, true, true}, {0, 0}, {}, d_);
  EXPECT_EQ(d_.serving[0], 1);
  EXPECT_NEAR(d_.sinr[0], 1e-6 / (noise_ + 1e-8 + 1e-7), 1e-12);
  EXPECT_EQ(alive.alive_uavs, 2);

  const SlotMetrics failed = eval_.Evaluate(rx, {true, false, true}, {0, 0}, {}, d_);
  EXPECT_EQ(d_.serving[0], 2);
  EXPECT_NEAR(d_.sinr[0], 1e-7 / (noise_ + 1e-8), 1e-12);  // UAV 1 adds no interference
  EXPECT_EQ(d_.load[1], 0);
  EXPECT_EQ(failed.alive_uavs, 1);
  EXPECT_DOUBLE_EQ(d_.uav_fly_power_w[0], 0.0);
  // Power: GBS + one alive UAV hovering.
  EXPECT_NEAR(failed.total_power_w, 20.0 + 168.4842 + 5.0, 1e-9);
}

TEST_F(SlotEvaluatorTest, TiesGoToTheLowestNodeIndex) {
  Eigen::ArrayXXd rx(1, 3);
  rx << 1e-7, 1e-7, 1e-7;
  (void)eval_.Evaluate(rx, {true, true, true}, {0, 0}, {}, d_);
  EXPECT_EQ(d_.serving[0], 0);
  rx << 1e-9, 1e-7, 1e-7;
  (void)eval_.Evaluate(rx, {true, true, true}, {0, 0}, {}, d_);
  EXPECT_EQ(d_.serving[0], 1);
}

TEST_F(SlotEvaluatorTest, LoadSharesTheBandwidth) {
  Eigen::ArrayXXd rx(3, 2);
  rx << 1e-9, 1e-6,   // users 0 and 1 on UAV 1
      1e-9, 1e-6,     //
      1e-6, 1e-9;     // user 2 alone on the GBS
  const SlotMetrics m = eval_.Evaluate(rx, {true, true}, {0}, {}, d_);
  EXPECT_EQ(d_.load[0], 1);
  EXPECT_EQ(d_.load[1], 2);
  const double sinr = 1e-6 / (noise_ + 1e-9);
  EXPECT_NEAR(d_.rate_bps[0], 20e6 / 2 * std::log2(1 + sinr), 1e-3);
  EXPECT_NEAR(d_.rate_bps[2], 20e6 / 1 * std::log2(1 + sinr), 1e-3);
  EXPECT_NEAR(m.sum_rate_bps, d_.rate_bps.sum(), 1e-3);
  EXPECT_NEAR(m.min_rate_bps, d_.rate_bps[0], 1e-6);
  EXPECT_DOUBLE_EQ(m.coverage, 1.0);
  // Jain of (r, r, 2r) = 16 / (3 * 6) = 0.8889.
  EXPECT_NEAR(m.jain, 16.0 / 18.0, 1e-9);
}

TEST_F(SlotEvaluatorTest, HandoffsCountChangedServingNodes) {
  Eigen::ArrayXXd rx(3, 3);
  rx << 1e-6, 1e-9, 1e-9,   // GBS
      1e-9, 1e-6, 1e-9,     // UAV 1
      1e-9, 1e-9, 1e-6;     // UAV 2
  SlotMetrics m = eval_.Evaluate(rx, {true, true, true}, {0, 0}, {}, d_);
  EXPECT_EQ(m.handoffs, 0);  // no previous slot
  m = eval_.Evaluate(rx, {true, true, true}, {0, 0}, {0, 1, 2}, d_);
  EXPECT_EQ(m.handoffs, 0);
  m = eval_.Evaluate(rx, {true, true, true}, {0, 0}, {1, 1, 0}, d_);
  EXPECT_EQ(m.handoffs, 2);
  // UAV 2 fails: its user moves to another node, which counts.
  m = eval_.Evaluate(rx, {true, true, false}, {0, 0}, {0, 1, 2}, d_);
  EXPECT_EQ(m.handoffs, 1);
  EXPECT_NE(d_.serving[2], 2);
}

SlotMetrics RewardExample() {
  SlotMetrics m;
  m.coverage = 0.5;
  m.energy_efficiency_bps_per_w = 1e6;  // EE_n = 0.5
  m.jain = 0.8;
  m.min_rate_bps = 2e6;  // Rmin_n capped at 1
  m.handoffs = 14;
  return m;
}

// The revised spec: the handoff term is 0.1 times the raw count C_ho.
TEST_F(SlotEvaluatorTest, RewardPenalisesTheRawHandoffCount) {
  // 1.75 + 0.05 + 0.4 + 0.5 - 0.1 * 14 = 1.3
  EXPECT_NEAR(eval_.Reward(RewardExample(), 140), 1.3, 1e-12);
}

// reward.handoff_per_user: the first spec's C_ho / M, for ablations.
TEST(SlotEvaluatorOption, HandoffPerUserDividesTheCountByM) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.reward.handoff_per_user = true;
  // 1.75 + 0.05 + 0.4 + 0.5 - 0.1 * 14 / 140 = 2.69
  EXPECT_NEAR(SlotEvaluator(SlotEvaluatorParamsOf(cfg)).Reward(RewardExample(), 140), 2.69, 1e-12);
}

}  // namespace
}  // namespace tag::envsim
