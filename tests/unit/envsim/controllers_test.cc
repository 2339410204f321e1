#include "services/envsim/run/controllers.h"

#include <gtest/gtest.h>

namespace tag::envsim {
namespace {

double MeanCoverage(const std::string& name, const SimConfig& cfg, int episodes) {
  auto c = std::move(MakeController(name).value());
  UavNetworkEnv env(cfg);
  std::vector<int> actions;
  double cov = 0;
  int slots = 0;
  for (int e = 0; e < episodes; ++e) {
    env.Reset(500 + e);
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
  cfg.failure.mode = "scheduled";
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

TEST(ControllersTest, MatchingMinimisesTotalDistance) {
  // Greedy would take (0 -> 0, cost 1) then (1 -> 1, cost 10): 11; optimal is 2 + 2 = 4.
  const std::vector<std::vector<double>> cost = {{1, 2}, {2, 10}};
  EXPECT_EQ(MatchAgentsToTargets(cost), (std::vector<int>{1, 0}));
}

TEST(ControllersTest, ActionTowardPicksTheClosestMove) {
  const SimConfig cfg = *ScenarioPreset("urban");
  UavKinematics kin(cfg);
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
