#include "services/envsim/model/uav_kinematics.h"
#include "services/envsim/env/sim_config.h"

#include <gtest/gtest.h>

namespace tag::envsim {
namespace {

SimConfig NoNoise() {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.uav.velocity_noise_std_mps = 0.0;
  return cfg;
}

TEST(KinematicsTest, InertiaTowardTheTarget) {
  UavKinematics kin(KinematicsParamsOf(NoNoise()));
  std::vector<UavState> u(1);
  u[0].pos_m = {500, 500, 100};
  Rng rng(1);
  kin.Move(u, {5}, rng);  // +x fast, 30 m/s
  EXPECT_DOUBLE_EQ(u[0].vel_mps.x(), 15.0);  // 0.5 * 0 + 0.5 * 30
  EXPECT_DOUBLE_EQ(u[0].pos_m.x(), 515.0);
  kin.Move(u, {5}, rng);
  EXPECT_DOUBLE_EQ(u[0].vel_mps.x(), 22.5);
}

TEST(KinematicsTest, SpeedIsClippedToVmax) {
  SimConfig cfg = NoNoise();
  cfg.uav.velocity_noise_std_mps = 0.0;
  UavKinematics kin(KinematicsParamsOf(cfg));
  std::vector<UavState> u(1);
  u[0].pos_m = {500, 500, 100};
  u[0].vel_mps = {30, 30, 0};
  Rng rng(1);
  kin.Move(u, {7}, rng);  // +y fast
  EXPECT_NEAR(u[0].vel_mps.norm(), 30.0, 1e-12);
}

TEST(KinematicsTest, CorridorAndAreaClampZeroTheVelocity) {
  UavKinematics kin(KinematicsParamsOf(NoNoise()));
  std::vector<UavState> u(1);
  u[0].pos_m = {999, 500, 119};
  u[0].vel_mps = {20, 0, 5};
  Rng rng(1);
  kin.Move(u, {9}, rng);  // +z
  EXPECT_DOUBLE_EQ(u[0].pos_m.z(), 120.0);
  EXPECT_DOUBLE_EQ(u[0].vel_mps.z(), 0.0);
  EXPECT_DOUBLE_EQ(u[0].pos_m.x(), 1000.0);
  EXPECT_DOUBLE_EQ(u[0].vel_mps.x(), 0.0);
}

TEST(KinematicsTest, ClosePairsArePushedApartToTheSafetyDistance) {
  UavKinematics kin(KinematicsParamsOf(NoNoise()));
  std::vector<UavState> u(3);
  u[0].pos_m = {500, 500, 100};
  u[1].pos_m = {504, 500, 100};
  u[2].pos_m = {600, 600, 100};
  EXPECT_EQ(kin.Separate(u), 1);
  EXPECT_NEAR((u[0].pos_m - u[1].pos_m).norm(), 10.0, 1e-12);
  EXPECT_NEAR(u[0].pos_m.x(), 497.0, 1e-12);  // symmetric about the midpoint 502
  EXPECT_NEAR(u[1].pos_m.x(), 507.0, 1e-12);
  // A failed UAV is not separated from.
  u[2].pos_m = u[0].pos_m;
  u[2].alive = false;
  EXPECT_EQ(kin.Separate(u), 0);
}

TEST(KinematicsTest, FailedUavsDoNotMove) {
  UavKinematics kin(KinematicsParamsOf(*ScenarioPreset("urban")));
  std::vector<UavState> u(1);
  u[0].pos_m = {500, 500, 100};
  u[0].alive = false;
  Rng rng(1);
  kin.Move(u, {5}, rng);
  EXPECT_EQ(u[0].pos_m, Eigen::Vector3d(500, 500, 100));
}

}  // namespace
}  // namespace tag::envsim
