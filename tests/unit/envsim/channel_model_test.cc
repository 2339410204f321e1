// Reference values (ns-3 style): computed by hand from the spec's formulas,
// see tests/reference/spec_reference.py for the same in Python.
#include "services/envsim/model/channel_model.h"
#include "services/envsim/env/sim_config.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tag::envsim {
namespace {

SimConfig Scenario(const std::string& name) { return *ScenarioPreset(name); }

TEST(ChannelModelTest, GbsPathLossAt100m) {
  ChannelModel ch(ChannelParamsOf(Scenario("urban")));
  // PL(d0 = 1 m) = 20 log10(4 pi 2e9 / 3e8) = 38.4624 dB, plus 35 log10(100).
  EXPECT_NEAR(ch.GbsPathLossDb(1.0), 38.4623721, 1e-6);
  EXPECT_NEAR(ch.GbsPathLossDb(100.0), 108.4623721, 1e-6);
}

TEST(ChannelModelTest, UrbanUserRightBelowUav) {
  ChannelModel ch(ChannelParamsOf(Scenario("urban")));
  EXPECT_NEAR(ch.LosProbability(90.0), 0.997716247, 1e-8);
  EXPECT_NEAR(ch.AirToGroundPathLossDb(100.0, 100.0), 80.1112444, 1e-6);
}

TEST(ChannelModelTest, UrbanUser300mOffAxisIsMostlyNlos) {
  ChannelModel ch(ChannelParamsOf(Scenario("urban")));
  const double d = std::hypot(100.0, 300.0);
  EXPECT_NEAR(ch.AirToGroundPathLossDb(100.0, d), 108.4071871, 1e-6);
}

TEST(ChannelModelTest, RuralUser300mOffAxisIsMostlyLos) {
  ChannelModel ch(ChannelParamsOf(Scenario("rural")));
  EXPECT_NEAR(ch.AirToGroundPathLossDb(100.0, std::hypot(100.0, 300.0)), 88.8581966, 1e-6);
}

TEST(ChannelModelTest, SuburbanUserAt45Degrees) {
  ChannelModel ch(ChannelParamsOf(Scenario("suburban")));
  EXPECT_NEAR(ch.AirToGroundPathLossDb(100.0, 100.0 * std::sqrt(2.0)), 83.0865260, 1e-6);
}

TEST(ChannelModelTest, FlatTopAntennaSwitchesAtHalfBeamwidth) {
  ChannelModel ch(ChannelParamsOf(Scenario("urban")));
  EXPECT_DOUBLE_EQ(ch.UavAntennaGainDbi(90.0), 10.0);   // boresight
  EXPECT_DOUBLE_EQ(ch.UavAntennaGainDbi(45.0), 10.0);   // phi = 45 <= Theta_B
  EXPECT_DOUBLE_EQ(ch.UavAntennaGainDbi(44.9), -10.0);  // side lobe
}

TEST(ChannelModelTest, NoisePowerOver20MHz) {
  ChannelModel ch(ChannelParamsOf(Scenario("urban")));
  EXPECT_NEAR(10.0 * std::log10(ch.NoisePowerMw()), -93.9897000, 1e-6);
}

TEST(ChannelModelTest, ReceivedPowerMatchesLinkBudgetInDb) {
  // The linear-domain kernel must agree with P_tx + G - PL in dB.
  const SimConfig cfg = Scenario("urban");
  ChannelModel ch(ChannelParamsOf(cfg));
  NodePositions nodes;
  nodes.x_m.resize(2);
  nodes.y_m.resize(2);
  nodes.z_m.resize(2);
  nodes.x_m << 500, 200;
  nodes.y_m << 500, 300;
  nodes.z_m << 25, 110;
  UserPositions users;
  users.x_m.resize(3);
  users.y_m.resize(3);
  users.x_m << 200, 260, 700;
  users.y_m << 300, 330, 900;
  Eigen::ArrayXXd rx;
  Eigen::ArrayXd shadow = Eigen::ArrayXd::Ones(3);
  shadow[2] = std::pow(10.0, -3.0 / 10.0);  // chi = +3 dB on user 2
  ch.ReceivedPowerMw(nodes, users, shadow, rx);
  for (int m = 0; m < 3; ++m) {
    const double dg = std::sqrt(std::pow(users.x_m[m] - 500, 2) + std::pow(users.y_m[m] - 500, 2) +
                                25.0 * 25.0);
    const double chi = (m == 2) ? 3.0 : 0.0;
    EXPECT_NEAR(10 * std::log10(rx(m, 0)), 43.0 - ch.GbsPathLossDb(dg) - chi, 1e-9);
    const double du = std::sqrt(std::pow(users.x_m[m] - 200, 2) +
                                std::pow(users.y_m[m] - 300, 2) + 110.0 * 110.0);
    const double theta = std::asin(110.0 / du) * 180.0 / M_PI;
    EXPECT_NEAR(10 * std::log10(rx(m, 1)),
                23.0 + ch.UavAntennaGainDbi(theta) - ch.AirToGroundPathLossDb(110.0, du), 1e-9);
  }
}

}  // namespace
}  // namespace tag::envsim
