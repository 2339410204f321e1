#include "services/envsim/env/network_env.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "common/agent_interface.h"
#include "services/envsim/env/vector_env.h"
#include "services/envsim/model/random.h"

namespace tag::envsim {
namespace {

// Everything an episode produces, for bit-for-bit comparison.
struct Trajectory {
  std::vector<double> numbers;
  std::vector<float> obs;
  bool operator==(const Trajectory& o) const = default;
};

Trajectory Rollout(const SimConfig& cfg, uint64_t seed, MobilityPhase phase) {
  UavNetworkEnv env(cfg);
  env.Reset(seed, phase);
  Trajectory t;
  std::vector<float> obs(env.spec().num_agents * env.spec().obs_dim);
  std::vector<float> state(env.spec().state_dim);
  std::vector<int> actions(env.spec().num_agents);
  for (int s = 0; !env.IsDone(); ++s) {
    for (int k = 0; k < env.spec().num_agents; ++k) actions[k] = (s * 7 + k * 3) % kNumActions;
    const StepResult r = env.Step(actions);
    t.numbers.insert(t.numbers.end(), {r.metrics.reward, r.metrics.coverage, r.metrics.jain,
                                       r.metrics.sum_rate_bps, double(r.metrics.handoffs)});
    for (const UavState& u : env.uavs())
      t.numbers.insert(t.numbers.end(), {u.pos_m.x(), u.pos_m.y(), u.pos_m.z(), double(u.alive)});
    t.numbers.insert(t.numbers.end(), env.users().x_m.begin(), env.users().x_m.end());
    env.Observations(obs.data());
    env.GlobalState(state.data());
    t.obs.insert(t.obs.end(), obs.begin(), obs.end());
    t.obs.insert(t.obs.end(), state.begin(), state.end());
  }
  return t;
}

class DeterminismTest : public ::testing::TestWithParam<std::string> {};

TEST_P(DeterminismTest, SameSeedSameTrajectoryBitForBit) {
  SimConfig cfg = *ScenarioPreset(GetParam());
  cfg.failure.probability = 1.0;  // exercise the failure stream too
  EXPECT_TRUE(Rollout(cfg, 11, MobilityPhase::kStandard) ==
              Rollout(cfg, 11, MobilityPhase::kStandard));
  EXPECT_TRUE(Rollout(cfg, 11, MobilityPhase::kEvacuation) ==
              Rollout(cfg, 11, MobilityPhase::kEvacuation));
}

TEST_P(DeterminismTest, DifferentSeedsDiffer) {
  const SimConfig cfg = *ScenarioPreset(GetParam());
  EXPECT_FALSE(Rollout(cfg, 11, MobilityPhase::kStandard) ==
               Rollout(cfg, 12, MobilityPhase::kStandard));
}

INSTANTIATE_TEST_SUITE_P(Scenarios, DeterminismTest,
                         ::testing::Values("urban", "suburban", "rural"));

TEST(NetworkEnvTest, ResetIsIndependentOfHistory) {
  // An env reused after other episodes gives the same episode as a fresh one.
  const SimConfig cfg = *ScenarioPreset("urban");
  UavNetworkEnv used(cfg);
  used.Reset(3);
  std::vector<int> hover(cfg.uav.count, 0);
  for (int i = 0; i < 50; ++i) used.Step(hover);
  used.Reset(5);
  UavNetworkEnv fresh(cfg);
  fresh.Reset(5);
  for (int i = 0; i < 20; ++i) {
    const StepResult a = used.Step(hover), b = fresh.Step(hover);
    ASSERT_EQ(a.metrics.reward, b.metrics.reward);
  }
}

TEST(NetworkEnvTest, SpecShapes) {
  UavNetworkEnv env(*ScenarioPreset("urban"));
  EXPECT_EQ(env.spec().num_agents, 4);
  EXPECT_EQ(env.spec().num_users, 140);
  EXPECT_EQ(env.spec().num_actions, 11);
  EXPECT_EQ(env.spec().obs_dim, 4 + 3 + 3 * 7 + 9 + 3);
  EXPECT_EQ(env.spec().episode_slots, 200);
}

TEST(NetworkEnvTest, TakeOffNearTheGbs) {
  const SimConfig cfg = *ScenarioPreset("urban");
  UavNetworkEnv env(cfg);
  env.Reset(9);
  for (const UavState& u : env.uavs()) {
    EXPECT_LE(std::hypot(u.pos_m.x() - 500, u.pos_m.y() - 500), 100.0 + 10.0);
    EXPECT_DOUBLE_EQ(u.pos_m.z(), 100.0);
    EXPECT_TRUE(u.vel_mps.isZero());
  }
}

TEST(NetworkEnvTest, ScheduledFailureAtSlot100) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.failure.mode = FailureMode::kScheduled;
  cfg.failure.uav = 2;
  cfg.failure.slot = 100;
  UavNetworkEnv env(cfg);
  env.Reset(1);
  std::vector<int> hover(4, 0);
  while (!env.IsDone()) {
    const StepResult r = env.Step(hover);
    EXPECT_EQ(r.metrics.alive_uavs, r.slot < 100 ? 4 : 3) << "slot " << r.slot;
    if (r.slot >= 100) {
      for (int s : env.detail().serving) ASSERT_NE(s, 3);  // agent 2 is node 3
    }
  }
  EXPECT_FALSE(env.UavAlive(2));
  env.Reset(1);  // a failure lasts until the episode ends
  EXPECT_TRUE(env.UavAlive(2));
}

// Several failures an episode (issue 23): counted by hand from the alive
// flags over seeded episodes, against the rules of FailureConfig.
struct FailureTally {
  std::vector<int> fail_slots;    // per UAV: the slot it was first down, -1 never
  std::vector<int> back_slots;    // per UAV: the slot it was up again, -1 never
  std::vector<int> alive_by_slot;
};

FailureTally CountFailures(UavNetworkEnv& env, uint64_t seed) {
  env.Reset(seed);
  const int k_u = env.spec().num_agents;
  FailureTally c{std::vector<int>(k_u, -1), std::vector<int>(k_u, -1), {}};
  std::vector<int> hover(k_u, 0);
  while (!env.IsDone()) {
    const int slot = env.slot();  // the slot about to be simulated: who serves it
    for (int k = 0; k < k_u; ++k) {
      if (!env.UavAlive(k) && c.fail_slots[k] < 0) c.fail_slots[k] = slot;
      if (env.UavAlive(k) && c.fail_slots[k] >= 0 && c.back_slots[k] < 0) c.back_slots[k] = slot;
    }
    c.alive_by_slot.push_back(env.Step(hover).metrics.alive_uavs);
  }
  return c;
}

TEST(NetworkEnvTest, TwoFailuresAtOneSlotInTheWindow) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.failure.probability = 1.0;
  cfg.failure.count = 2;
  UavNetworkEnv env(cfg);
  for (uint64_t seed = 1; seed <= 30; ++seed) {
    const FailureTally c = CountFailures(env, seed);
    std::vector<int> failed;
    for (int k = 0; k < 4; ++k)
      if (c.fail_slots[k] >= 0) failed.push_back(k);
    ASSERT_EQ(failed.size(), 2u) << "seed " << seed;
    const int slot = c.fail_slots[failed[0]];
    EXPECT_EQ(c.fail_slots[failed[1]], slot) << "seed " << seed;  // not staggered: one slot
    EXPECT_GE(slot, 50);
    EXPECT_LE(slot, 150);
    for (int t = 0; t < 200; ++t) EXPECT_EQ(c.alive_by_slot[t], t < slot ? 4 : 2) << "slot " << t;
    EXPECT_EQ(c.back_slots, std::vector<int>(4, -1));  // no recovery asked
  }
}

TEST(NetworkEnvTest, HalfOfSixteenStaggered) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.uav.count = 16;
  cfg.failure.probability = 1.0;
  cfg.failure.share = 0.5;  // 8 of 16
  cfg.failure.staggered = true;
  ASSERT_EQ(FailureCount(cfg.failure, 16), 8);
  UavNetworkEnv env(cfg);
  int distinct_slot_sets = 0;
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    const FailureTally c = CountFailures(env, seed);
    std::vector<int> slots;
    for (int s : c.fail_slots)
      if (s >= 0) slots.push_back(s);
    ASSERT_EQ(slots.size(), 8u) << "seed " << seed;
    std::sort(slots.begin(), slots.end());
    EXPECT_GE(slots.front(), 50);
    EXPECT_LE(slots.back(), 150);
    if (slots.front() != slots.back()) ++distinct_slot_sets;
    // Alive = 16 minus the failures due by each slot.
    for (int t = 0; t < 200; ++t) {
      const int due = static_cast<int>(std::count_if(slots.begin(), slots.end(), [&](int s) { return s <= t; }));
      EXPECT_EQ(c.alive_by_slot[t], 16 - due) << "seed " << seed << " slot " << t;
    }
  }
  EXPECT_EQ(distinct_slot_sets, 10);  // staggered: never all at one slot (8 draws of 101)
}

// Urban, UAV 1 down from slot 50 and back at slot 80 (the failure plan).
SimConfig UavOneDownFrom50To80() {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.failure.mode = FailureMode::kScheduled;
  cfg.failure.uav = 1;
  cfg.failure.slot = 50;
  cfg.failure.recover_after_slots = 30;
  return cfg;
}

TEST(NetworkEnvTest, AFailedUavComesBackWhereItStopped) {
  UavNetworkEnv env(UavOneDownFrom50To80());
  const FailureTally c = CountFailures(env, 3);
  EXPECT_EQ(c.fail_slots, (std::vector<int>{-1, 50, -1, -1}));
  EXPECT_EQ(c.back_slots, (std::vector<int>{-1, 80, -1, -1}));  // down for slots 50..79
  for (int t = 0; t < 200; ++t) EXPECT_EQ(c.alive_by_slot[t], t >= 50 && t < 80 ? 3 : 4) << t;
  // Where it stopped, at rest, and serving again.
  env.Reset(3);
  std::vector<int> east(4, 5);  // +x fast
  Eigen::Vector3d stopped;
  while (env.slot() < 80) {
    env.Step(east);
    if (env.slot() == 50) stopped = env.uavs()[1].pos_m;
    if (env.slot() > 50 && env.slot() < 80) {
      EXPECT_EQ(env.uavs()[1].pos_m, stopped);
    }
  }
  EXPECT_TRUE(env.UavAlive(1));
  EXPECT_EQ(env.uavs()[1].pos_m, stopped);
  EXPECT_TRUE(env.uavs()[1].vel_mps.isZero());
  std::vector<float> obs(env.spec().obs_dim);
  env.Observation(1, obs.data());
  EXPECT_NE(obs[ObservationLayout::kGbs], 0.0f);  // observed again
}

// The service's restarted actor: envsim fails the UAV as slot 50 begins
// (FailUav after 50 steps) and brings it back as slot 80 begins
// (RecoverUav after 80): the episode is the planned one's, every slot.
TEST(NetworkEnvTest, ExternalFailAndRecoverEqualThePlannedOnes) {
  const SimConfig planned_cfg = UavOneDownFrom50To80();
  SimConfig external_cfg = planned_cfg;
  external_cfg.failure.mode = FailureMode::kNone;
  UavNetworkEnv planned(planned_cfg), external(external_cfg);
  planned.Reset(7);
  external.Reset(7);
  std::vector<int> actions = {5, 1, 3, 6};
  std::vector<float> a(planned.spec().obs_dim * 4), b(a.size());
  for (int t = 0; t < 200; ++t) {
    if (t == 50) external.FailUav(1);
    if (t == 80) external.RecoverUav(1);
    planned.Observations(a.data());
    external.Observations(b.data());
    ASSERT_EQ(a, b) << "slot " << t;
    ASSERT_EQ(planned.UavAlive(1), external.UavAlive(1)) << "slot " << t;
    const StepResult p = planned.Step(actions), e = external.Step(actions);
    ASSERT_EQ(p.metrics.reward, e.metrics.reward) << "slot " << t;
    ASSERT_EQ(planned.uavs()[1].pos_m, external.uavs()[1].pos_m) << "slot " << t;
    actions[t % 4] = (actions[t % 4] + 1) % 7;
  }
  EXPECT_TRUE(external.UavAlive(1));
  // A UAV grounded for the episode (uav.active_min) is not brought back.
  SimConfig varied = *ScenarioPreset("urban");
  varied.uav.count = 8;
  varied.uav.active_min = 4;
  varied.failure.mode = FailureMode::kNone;
  UavNetworkEnv env(varied);
  uint64_t seed = 1;
  while (env.Reset(seed), env.active_fleet() == 8) ++seed;
  int grounded = 0;
  while (env.UavAlive(grounded)) ++grounded;
  env.RecoverUav(grounded);
  EXPECT_FALSE(env.UavAlive(grounded));
  EXPECT_EQ(env.AliveCount(), env.active_fleet());
}

TEST(NetworkEnvTest, AUavFailsAtMostOnceAnEpisode) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.failure.probability = 1.0;
  cfg.failure.count = 2;
  cfg.failure.staggered = true;
  cfg.failure.recover_after_slots = 1;  // back at once: the second draw could pick it again
  UavNetworkEnv env(cfg);
  for (uint64_t seed = 1; seed <= 30; ++seed) {
    const FailureTally c = CountFailures(env, seed);
    EXPECT_EQ(std::count_if(c.fail_slots.begin(), c.fail_slots.end(), [](int s) { return s >= 0; }), 2)
        << "seed " << seed;
  }
}

TEST(NetworkEnvTest, VariedFleetSizesGroundTheRest) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.uav.count = 8;
  cfg.uav.active_min = 4;
  cfg.failure.mode = FailureMode::kNone;
  UavNetworkEnv env(cfg);
  std::vector<int> seen(9, 0);
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    env.Reset(seed);
    const int size = env.active_fleet();
    ASSERT_GE(size, 4);
    ASSERT_LE(size, 8);
    ++seen[size];
    std::vector<float> obs(env.spec().obs_dim);
    for (int k = 0; k < 8; ++k) {
      env.Observation(k, obs.data());
      const bool zero = std::all_of(obs.begin(), obs.end(), [](float x) { return x == 0.0f; });
      EXPECT_EQ(zero, !env.UavAlive(k)) << "seed " << seed << " uav " << k;  // grounded: all zeros
    }
    const FailureTally c = CountFailures(env, seed);
    for (int alive : c.alive_by_slot) ASSERT_EQ(alive, size) << "seed " << seed;  // from slot 0 on
  }
  for (int size = 4; size <= 8; ++size) EXPECT_GT(seen[size], 0) << size;  // every size drawn
  EXPECT_EQ(seen[0] + seen[1] + seen[2] + seen[3], 0);
  // With a share of failures, the share is of the flying fleet: 0.5 of it.
  cfg.failure.mode = FailureMode::kRandom;
  cfg.failure.probability = 1.0;
  cfg.failure.share = 0.5;
  UavNetworkEnv failing(cfg);
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    failing.Reset(seed);
    const int size = failing.active_fleet();
    const FailureTally c = CountFailures(failing, seed);
    EXPECT_EQ(c.alive_by_slot.back(), size - std::max(1, static_cast<int>(std::lround(0.5 * size))))
        << "seed " << seed;
  }
}

TEST(NetworkEnvTest, OneFailureDrawsAsTheFirstVersionDid) {
  // count = 1, not staggered: the plan is the first version's (whether,
  // when, then who among the alive), so its runs are unchanged.
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.failure.probability = 1.0;
  UavNetworkEnv env(cfg);
  env.Reset(5);
  Rng rng = MakeStream(5, RandomStream::kFailures);
  std::bernoulli_distribution happens(1.0);
  std::uniform_int_distribution<int> slot(50, 150);
  ASSERT_TRUE(happens(rng));
  const int when = slot(rng);
  std::uniform_int_distribution<size_t> pick(0, 3);
  const int who = static_cast<int>(pick(rng));
  const FailureTally c = CountFailures(env, 5);
  std::vector<int> expected(4, -1);
  expected[who] = when;
  EXPECT_EQ(c.fail_slots, expected);
}

TEST(NetworkEnvTest, RandomFailuresFollowTheSpec) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.episode.slots = 160;
  UavNetworkEnv env(cfg);
  int failed_episodes = 0;
  const int episodes = 400;
  std::vector<int> hover(4, 0);
  for (int e = 0; e < episodes; ++e) {
    env.Reset(1000 + e);
    int first_fail_slot = -1;
    while (!env.IsDone()) {
      const StepResult r = env.Step(hover);
      if (first_fail_slot < 0 && r.metrics.alive_uavs < 4) first_fail_slot = r.slot;
      EXPECT_GE(r.metrics.alive_uavs, 3);  // at most one failure an episode
    }
    if (first_fail_slot >= 0) {
      ++failed_episodes;
      EXPECT_GE(first_fail_slot, 50);
      EXPECT_LE(first_fail_slot, 150);
    }
  }
  // Binomial(400, 0.5): 6 sigma is 60.
  EXPECT_NEAR(failed_episodes, episodes / 2, 60);
}

TEST(NetworkEnvTest, ExternalFailureZeroesObservationAndRemovesNeighbour) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.failure.mode = FailureMode::kNone;
  UavNetworkEnv env(cfg);
  env.Reset(4);
  const int dim = env.spec().obs_dim;
  std::vector<float> obs(4 * dim);
  env.Observations(obs.data());
  // Take-off: all four within R_comm of each other, so 3 present neighbours each.
  for (int k = 0; k < 4; ++k)
    for (int s = 0; s < 3; ++s)
      EXPECT_EQ(obs[k * dim + ObservationLayout::kNeighbours + s * 7 + 6], 1.0f);
  env.FailUav(1);
  env.FailUav(1);  // idempotent
  env.Observations(obs.data());
  for (int d = 0; d < dim; ++d) EXPECT_EQ(obs[1 * dim + d], 0.0f);
  for (int k : {0, 2, 3}) {
    const float* o = &obs[k * dim + ObservationLayout::kNeighbours];
    EXPECT_EQ(o[6], 1.0f);
    EXPECT_EQ(o[7 + 6], 1.0f);
    for (int i = 0; i < 7; ++i) EXPECT_EQ(o[14 + i], 0.0f);  // the absent slot is all zeros
  }
  std::vector<int> hover(4, 0);
  const StepResult r = env.Step(hover);
  EXPECT_EQ(r.metrics.alive_uavs, 3);
}

TEST(NetworkEnvTest, ObservationFollowsTheSpecLayout) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.failure.mode = FailureMode::kNone;
  UavNetworkEnv env(cfg);
  env.Reset(8);
  std::vector<int> actions = {5, 6, 9, 0};
  for (int i = 0; i < 3; ++i) env.Step(actions);
  const int dim = env.spec().obs_dim;
  std::vector<float> o(dim);
  env.Observation(0, o.data());
  const UavState& me = env.uavs()[0];
  EXPECT_FLOAT_EQ(o[0], float((me.pos_m.z() - 80.0) / 40.0));
  EXPECT_FLOAT_EQ(o[1], float(me.vel_mps.x() / 30.0));
  EXPECT_FLOAT_EQ(o[4], float((500.0 - me.pos_m.x()) / 1000.0));
  EXPECT_FLOAT_EQ(o[6], float((25.0 - me.pos_m.z()) / 1000.0));
  // Neighbours nearest first.
  double prev = 0;
  for (int s = 0; s < 3; ++s) {
    const float* n = &o[ObservationLayout::kNeighbours + s * 7];
    const double d = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    EXPECT_GE(d, prev - 1e-7);
    prev = d;
  }
  // The 3 x 3 grid counts at most every user once; the served share matches the load.
  float grid_sum = 0;
  for (int i = 0; i < 9; ++i) grid_sum += o[ObservationLayout::Grid(4) + i];
  EXPECT_LE(grid_sum, 1.0f + 1e-5f);
  EXPECT_FLOAT_EQ(o[ObservationLayout::Served(4)], env.detail().load[1] / 140.0f);
}

TEST(NetworkEnvTest, ObservationUserCuesCountEachCellAndTheServedCentroid) {
  // The spec's user cues worked by hand from the users' positions and the
  // association: per 200 m cell of the UAV-centred 3 x 3 grid (row-major in
  // y), the users in [x0 + 200 i, x0 + 200 (i + 1)) x [y0 + 200 j, ...) over
  // M; the served share and the served users' centroid offset / 1000.
  // M = 143 and 301 too: the counting runs four users at a time and then the
  // rest, in chunks of 256 users.
  for (int users_count : {140, 143, 301}) {
    SimConfig cfg = *ScenarioPreset("urban");
    cfg.failure.mode = FailureMode::kNone;
    cfg.users.count = users_count;
    UavNetworkEnv env(cfg);
    env.Reset(5);
    const int n = env.spec().num_agents, m_count = env.spec().num_users;
    std::vector<float> o(env.spec().obs_dim);
    int users_in_grids = 0, served_seen = 0;
    for (int slot = 0; slot < 40; ++slot) {
      env.Step({slot % kNumActions, 2, 7, 9});
      const UserPositions& users = env.users();
      for (int k = 0; k < n; ++k) {
        env.Observation(k, o.data());
        const UavState& me = env.uavs()[k];
        const double x0 = me.pos_m.x() - 300.0, y0 = me.pos_m.y() - 300.0;
        for (int j = 0; j < 3; ++j) {
          for (int i = 0; i < 3; ++i) {
            int count = 0;
            for (int m = 0; m < m_count; ++m) {
              const double x = users.x_m[m], y = users.y_m[m];
              count += x >= x0 + 200.0 * i && x < x0 + 200.0 * (i + 1) && y >= y0 + 200.0 * j &&
                       y < y0 + 200.0 * (j + 1);
            }
            users_in_grids += count;
            ASSERT_NEAR(o[ObservationLayout::Grid(n) + 3 * j + i], double(count) / m_count, 1e-6)
                << "M = " << m_count << ", slot " << slot << " UAV " << k << " cell " << i << ","
                << j;
          }
        }
        double sx = 0, sy = 0;
        int served = 0;
        for (int m = 0; m < m_count; ++m) {
          if (env.detail().serving[m] != k + 1) continue;
          sx += users.x_m[m];
          sy += users.y_m[m];
          ++served;
        }
        const float* srv = &o[ObservationLayout::Served(n)];
        ASSERT_NEAR(srv[0], double(served) / m_count, 1e-6) << "slot " << slot << " UAV " << k;
        if (served == 0) continue;
        ++served_seen;
        ASSERT_NEAR(srv[1], (sx / served - me.pos_m.x()) / 1000.0, 1e-6) << "slot " << slot;
        ASSERT_NEAR(srv[2], (sy / served - me.pos_m.y()) / 1000.0, 1e-6) << "slot " << slot;
      }
    }
    // Positive controls: the grids held users and UAVs served some.
    EXPECT_GT(users_in_grids, 0) << "M = " << m_count;
    EXPECT_GT(served_seen, 0) << "M = " << m_count;
  }
}

TEST(NetworkEnvTest, FirstSlotHasNoHandoffs) {
  UavNetworkEnv env(*ScenarioPreset("urban"));
  env.Reset(2);
  std::vector<int> fast(4, 5);
  EXPECT_EQ(env.Step(fast).metrics.handoffs, 0);
}

TEST(VectorEnvTest, BatchEqualsIndividualEnvironments) {
  const SimConfig cfg = *ScenarioPreset("suburban");
  VectorEnv batch(cfg, 3, 100);
  batch.Reset(7, MobilityPhase::kStandard);
  std::vector<UavNetworkEnv> single;
  for (int i = 0; i < 3; ++i) {
    single.emplace_back(cfg);
    single.back().Reset(EpisodeSeed(100, 7 + i));  // the batch starting at episode 7
  }
  std::vector<int> actions(12);
  std::vector<StepResult> results;
  for (int s = 0; s < 30; ++s) {
    for (int i = 0; i < 12; ++i) actions[i] = (s + i) % kNumActions;
    batch.Step(actions, results);
    for (int i = 0; i < 3; ++i) {
      std::vector<int> a(actions.begin() + 4 * i, actions.begin() + 4 * i + 4);
      ASSERT_EQ(single[i].Step(a).metrics.reward, results[i].metrics.reward);
    }
  }
  EXPECT_NE(results[0].metrics.reward, results[1].metrics.reward);
}

// The flown distance that metrics.csv reports (uav_distance_m): per slot the
// mean over the K_U UAVs of |p(t+1) - p(t)|, a failed UAV counting 0.
TEST(NetworkEnvTest, FlownDistanceIsTheMeanOverUavsOfEachMove) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.failure.mode = FailureMode::kScheduled;
  cfg.failure.uav = 1;
  cfg.failure.slot = 5;
  UavNetworkEnv env(cfg);
  env.Reset(3);
  std::vector<int> actions(4, 5);  // +x at 30 m/s
  for (int t = 0; t < 10; ++t) {
    std::vector<Eigen::Vector3d> before;
    for (const UavState& u : env.uavs()) before.push_back(u.pos_m);
    const StepResult r = env.Step(actions);
    double sum = 0;
    for (int k = 0; k < 4; ++k) sum += (env.uavs()[k].pos_m - before[k]).norm();
    EXPECT_NEAR(r.mean_uav_distance_m, sum / 4, 1e-9) << "slot " << t;
    EXPECT_GT(r.mean_uav_distance_m, 0.0);
  }
  // From slot 5 on, UAV 1 is down and does not move.
  EXPECT_FALSE(env.UavAlive(1));
}

}  // namespace
}  // namespace tag::envsim
