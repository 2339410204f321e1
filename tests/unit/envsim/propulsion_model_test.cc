#include "services/envsim/model/propulsion_model.h"
#include "services/envsim/env/sim_config.h"

#include <gtest/gtest.h>

namespace tag::envsim {
namespace {

TEST(PropulsionModelTest, HoverPowerIsBladePlusInduced) {
  PropulsionModel p(PropulsionConfig{});
  EXPECT_NEAR(p.PowerW(0.0), 79.8563 + 88.6279, 1e-9);
}

TEST(PropulsionModelTest, ReferenceValues) {
  PropulsionModel p(PropulsionConfig{});
  EXPECT_NEAR(p.PowerW(10.0), 126.0290741, 1e-6);
  EXPECT_NEAR(p.PowerW(30.0), 356.2839751, 1e-6);
}

TEST(PropulsionModelTest, MinimumPowerNear10mps) {
  // Zeng et al. 2019: the power-minimising speed is about 10 m/s.
  PropulsionModel p(PropulsionConfig{});
  double best_v = 0, best_p = 1e9;
  for (double v = 0; v <= 30.0; v += 0.01) {
    if (p.PowerW(v) < best_p) {
      best_p = p.PowerW(v);
      best_v = v;
    }
  }
  EXPECT_NEAR(best_v, 10.21, 0.05);
  EXPECT_NEAR(best_p, 126.0027, 1e-3);
  EXPECT_LT(p.PowerW(10.0), p.PowerW(0.0));
  EXPECT_GT(p.PowerW(30.0), p.PowerW(0.0));
}

}  // namespace
}  // namespace tag::envsim
