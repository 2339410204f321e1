#include "services/envsim/model/user_mobility.h"
#include "services/envsim/env/sim_config.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tag::envsim {
namespace {

struct Case {
  std::string scenario;
  MobilityPhase phase;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.scenario << "/" << PhaseName(c.phase); }

class MobilityBoundsTest : public ::testing::TestWithParam<Case> {};

TEST_P(MobilityBoundsTest, UsersStayInTheAreaOverLongRuns) {
  const SimConfig cfg = *ScenarioPreset(GetParam().scenario);
  UserMobility mob(cfg.users, cfg.uav.count, cfg.area.size_m, cfg.episode.slot_s);
  Rng rng = MakeStream(42, RandomStream::kUsers);
  mob.Reset(GetParam().phase, rng);
  const double limit = cfg.users.offset_limit_sigmas * cfg.users.cluster_sigma_m;
  Eigen::ArrayXd px = mob.positions().x_m, py = mob.positions().y_m;
  for (int t = 0; t < 5000; ++t) {
    mob.Step(rng);
    const UserPositions& p = mob.positions();
    ASSERT_GE(p.x_m.minCoeff(), 0.0);
    ASSERT_LE(p.x_m.maxCoeff(), cfg.area.size_m);
    ASSERT_GE(p.y_m.minCoeff(), 0.0);
    ASSERT_LE(p.y_m.maxCoeff(), cfg.area.size_m);
    if (mob.clustered()) {
      for (int j = 0; j < mob.centres().rows(); ++j) {
        ASSERT_GE(mob.centres()(j, 0), 0.0);
        ASSERT_LE(mob.centres()(j, 0), cfg.area.size_m);
      }
      // A user is within 3 sigma_c of its centre (reflection only shortens it).
      for (int m = 0; m < p.size(); ++m) {
        const auto& c = mob.centres().row(mob.group_of_user()[m]);
        ASSERT_LE(std::hypot(p.x_m[m] - c(0), p.y_m[m] - c(1)), limit + 1e-9);
      }
    } else {
      // Gauss-Markov speeds are capped at 15 m/s: no jump longer than that.
      const double step = std::sqrt(((p.x_m - px).square() + (p.y_m - py).square()).maxCoeff());
      ASSERT_LE(step, cfg.users.max_speed_mps * cfg.episode.slot_s + 1e-9);
    }
    px = p.x_m;
    py = p.y_m;
  }
}

INSTANTIATE_TEST_SUITE_P(
    AllScenariosAndPhases, MobilityBoundsTest,
    ::testing::Values(Case{"urban", MobilityPhase::kStandard},
                      Case{"urban", MobilityPhase::kMerging},
                      Case{"urban", MobilityPhase::kEvacuation},
                      Case{"suburban", MobilityPhase::kStandard},
                      Case{"rural", MobilityPhase::kStandard},
                      Case{"rural", MobilityPhase::kMerging},
                      Case{"rural", MobilityPhase::kEvacuation}),
    [](const auto& info) {
      return info.param.scenario + "_" + PhaseName(info.param.phase);
    });

TEST(MobilityTest, ClustersHave28UsersEach) {
  const SimConfig cfg = *ScenarioPreset("urban");
  UserMobility mob(cfg.users, cfg.uav.count, cfg.area.size_m, cfg.episode.slot_s);
  Rng rng = MakeStream(1, RandomStream::kUsers);
  mob.Reset(MobilityPhase::kStandard, rng);
  std::vector<int> count(5, 0);
  for (int g : mob.group_of_user()) ++count[g];
  for (int c : count) EXPECT_EQ(c, 28);
  for (int j = 0; j < 5; ++j) {  // centres start in [100, 900]^2
    EXPECT_GE(mob.centres()(j, 0), 100.0);
    EXPECT_LE(mob.centres()(j, 1), 900.0);
  }
}

TEST(MobilityTest, MergingGathersAndEvacuationDisperses) {
  const SimConfig cfg = *ScenarioPreset("urban");
  auto mean_distance_to_centre = [&](MobilityPhase phase) {
    UserMobility mob(cfg.users, cfg.uav.count, cfg.area.size_m, cfg.episode.slot_s);
    Rng rng = MakeStream(7, RandomStream::kUsers);
    mob.Reset(phase, rng);
    for (int t = 0; t < 30; ++t) mob.Step(rng);
    const UserPositions& p = mob.positions();
    return ((p.x_m - 500).square() + (p.y_m - 500).square()).sqrt().mean();
  };
  const double standard = mean_distance_to_centre(MobilityPhase::kStandard);
  EXPECT_LT(mean_distance_to_centre(MobilityPhase::kMerging), standard - 100);
  EXPECT_GT(mean_distance_to_centre(MobilityPhase::kEvacuation), standard + 100);
}

TEST(MobilityTest, PhaseScheduleOfThePaper) {
  PhaseConfig p;
  EXPECT_EQ(PhaseForEpisode(0, p), MobilityPhase::kStandard);
  EXPECT_EQ(PhaseForEpisode(1599, p), MobilityPhase::kStandard);
  EXPECT_EQ(PhaseForEpisode(1600, p), MobilityPhase::kMerging);
  EXPECT_EQ(PhaseForEpisode(3299, p), MobilityPhase::kMerging);
  EXPECT_EQ(PhaseForEpisode(3300, p), MobilityPhase::kEvacuation);
}

}  // namespace
}  // namespace tag::envsim
