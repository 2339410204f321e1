#include "services/envsim/run/controllers.h"

#include <gtest/gtest.h>

namespace tag::envsim {
namespace {

double MeanCoverage(const std::string& name, const SimConfig& cfg, int episodes,
                    MobilityPhase phase = MobilityPhase::kStandard) {
  auto c = std::move(MakeController(name).value());
  UavNetworkEnv env(cfg);
  std::vector<int> actions;
  double cov = 0;
  int slots = 0;
  for (int e = 0; e < episodes; ++e) {
    env.Reset(500 + e, phase);
    c->Reset(env, 0, e);
    while (!env.IsDone()) {
      c->Act(env, actions);
      cov += env.Step(actions).metrics.coverage;
      ++slots;
    }
  }
  return cov / slots;
}

TEST(ControllersTest, KMeansCoversFarMoreThanHoverAndRandom) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.episode.slots = 100;
  const double kmeans = MeanCoverage("kmeans", cfg, 3);
  const double hover = MeanCoverage("hover", cfg, 3);
  const double random = MeanCoverage("random", cfg, 3);
  EXPECT_GT(kmeans, hover + 0.3);
  EXPECT_GT(kmeans, random + 0.3);
}

TEST(ControllersTest, KMeansReclustersIntoOneGroupFewerAfterAFailure) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.failure.mode = FailureMode::kScheduled;
  cfg.failure.uav = 1;
  cfg.failure.slot = 20;
  UavNetworkEnv env(cfg);
  env.Reset(3);
  KMeansController km;
  km.Reset(env, 0, 0);
  std::vector<int> actions;
  for (int s = 0; s < 40; ++s) {
    km.Act(env, actions);
    EXPECT_EQ(static_cast<int>(km.centroids().size()), env.AliveCount() + 1);
    // Alive UAVs fly to distinct centroids; the failed one to none.
    std::vector<int> used;
    for (int k = 0; k < 4; ++k) {
      if (!env.UavAlive(k)) {
        EXPECT_EQ(km.target_of_agent()[k], -1);
        continue;
      }
      const int t = km.target_of_agent()[k];
      EXPECT_EQ(std::count(used.begin(), used.end(), t), 0);
      used.push_back(t);
    }
    env.Step(actions);
  }
  EXPECT_EQ(env.AliveCount(), 3);
}

// The greedy planner does not fail where K-Means does: in the merging
// phase every group heads for the map's centre, where the GBS is, and
// K-Means stacks the UAVs over the merged crowd, each interfering with the
// others; the planner scores the interference and spreads them.  In the
// standard phase it covers far more than hovering at the base.
TEST(ControllersTest, GreedyCoversMoreThanKMeansInMergingAndFarMoreThanHover) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.episode.slots = 100;
  EXPECT_GT(MeanCoverage("greedy", cfg, 2, MobilityPhase::kMerging),
            MeanCoverage("kmeans", cfg, 2, MobilityPhase::kMerging));
  EXPECT_GT(MeanCoverage("greedy", cfg, 2), MeanCoverage("hover", cfg, 2) + 0.3);
}

TEST(ControllersTest, GreedyScoreIsCoverageAndAHundredthTowardTheThreshold) {
  // Coverage 0.5; rates 0.5 and 2 Mbit/s against R_th 1 Mbit/s: min(., 1)
  // gives 0.5 and 1, their mean 0.75, so 0.5 + 0.01 x 0.75 = 0.5075.
  SlotMetrics m;
  m.coverage = 0.5;
  SlotDetail d;
  d.rate_bps.resize(2);
  d.rate_bps << 0.5e6, 2e6;
  EXPECT_DOUBLE_EQ(GreedyCoverageController::Score(m, d, 1e6), 0.5075);
}

TEST(ControllersTest, GreedyPointsAreTheGridsCellCentresAtTakeOffAltitude) {
  // 12 x 12 cells of 1000 / 12 m over the urban area: point 22 is column
  // 10, row 1, centred at (10.5, 1.5) x 83.33 m = (875, 125), at 100 m.
  const SimConfig cfg = *ScenarioPreset("urban");
  UavNetworkEnv env(cfg);
  env.Reset(1);
  GreedyCoverageController g;
  g.Reset(env, 0, 0);
  const Eigen::Vector3d p = g.PointPosition(22);
  EXPECT_NEAR(p.x(), 875.0, 1e-9);
  EXPECT_NEAR(p.y(), 125.0, 1e-9);
  EXPECT_NEAR(p.z(), 100.0, 1e-9);
  // After a slot every alive UAV has a point, and flies toward it.
  std::vector<int> actions;
  g.Act(env, actions);
  for (int k = 0; k < 4; ++k) {
    ASSERT_GE(g.point_of_agent()[k], 0);
    EXPECT_EQ(actions[k], ActionToward(env.kinematics(), env.uavs()[k],
                                       g.PointPosition(g.point_of_agent()[k])));
  }
}

TEST(ControllersTest, MatchingMinimisesTotalDistance) {
  // Greedy would take (0 -> 0, cost 1) then (1 -> 1, cost 10): 11; optimal is 2 + 2 = 4.
  const std::vector<std::vector<double>> cost = {{1, 2}, {2, 10}};
  EXPECT_EQ(MatchAgentsToTargets(cost), (std::vector<int>{1, 0}));
}

TEST(ControllersTest, ActionTowardPicksTheClosestMove) {
  const SimConfig cfg = *ScenarioPreset("urban");
  UavKinematics kin(KinematicsParamsOf(cfg));
  UavState u;
  u.pos_m = {500, 500, 100};
  EXPECT_EQ(ActionToward(kin, u, {800, 500, 100}), 5);   // +x fast
  EXPECT_EQ(ActionToward(kin, u, {500, 495, 100}), 4);   // -y slow
  EXPECT_EQ(ActionToward(kin, u, {500, 500, 100}), 0);   // hover
  EXPECT_EQ(ActionToward(kin, u, {500, 500, 120}), 9);   // +z
}

TEST(ControllersTest, UnknownControllerIsRefused) {
  EXPECT_FALSE(MakeController("qlearning").ok());
}

}  // namespace
}  // namespace tag::envsim
