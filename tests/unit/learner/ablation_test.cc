// The switches of the fair comparison and its ablations (issue "A fair test
// of the paper's claims"): the attention actor, ROS of the actor's input,
// the ego skip, the critic's neighbour set, late samples, the per-update
// diagnostics and the settings a run records.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "services/envsim/env/network_env.h"
#include "services/learner/mappo/mappo.h"
#include "services/learner/mappo/rollout.h"
#include "services/learner/nets/networks.h"
#include "services/learner/run/trainer.h"

namespace tag::learn {
namespace {

namespace fs = std::filesystem;
constexpr int kObs = 40, kActions = 11;  // K_U = 4: 19 + 3 neighbour slots of 7

// An observation with `present` neighbour slots filled (nearest first, as
// envsim sorts them) and random everything else.
std::vector<float> Observation(int present, std::mt19937_64& rng) {
  std::normal_distribution<float> n(0.0f, 0.5f);
  std::vector<float> o(kObs);
  for (float& x : o) x = n(rng);
  for (int s = 0; s < 3; ++s) {
    float* slot = &o[PolicyArch::kNeighbourOffset + PolicyArch::kNeighbourSize * s];
    if (s < present) {
      slot[PolicyArch::kNeighbourFeatures] = 1.0f;
    } else {
      std::fill_n(slot, PolicyArch::kNeighbourSize, 0.0f);
    }
  }
  return o;
}

ActorNet PerturbedActor(const PolicyArch& arch) {
  ActorNet net(arch);
  torch::NoGradGuard g;  // away from the near-uniform start, so outputs differ
  for (auto& p : net->parameters()) p.add_(torch::randn_like(p) * 0.3);
  return net;
}

TEST(AttentionActorTest, EigenPolicyMatchesTorchForEveryNeighbourCount) {
  torch::manual_seed(11);
  const PolicyArch arch = PolicyArch::Attention(kObs, kActions);
  ActorNet net = PerturbedActor(arch);
  const ActorPolicy policy(net->Export(3));
  std::mt19937_64 rng(1);
  std::vector<float> batch;
  for (int j = 0; j < 8; ++j) {
    const std::vector<float> o = Observation(j % 4, rng);  // 0, 1, 2 and 3 present
    batch.insert(batch.end(), o.begin(), o.end());
  }
  const torch::Tensor obs = torch::from_blob(batch.data(), {8, kObs}).clone();
  const torch::Tensor lp = net->LogProbs(obs).contiguous();
  std::vector<float> out(8 * kActions);
  policy.LogProbsBatch(batch.data(), 8, out.data());
  for (int j = 0; j < 8; ++j)
    for (int a = 0; a < kActions; ++a)
      EXPECT_NEAR(out[j * kActions + a], lp[j][a].item<float>(), 1e-5) << j << "," << a;
  ActorNet other(arch);  // Import is the inverse of Export
  other->Import(policy.weights());
  EXPECT_TRUE(torch::allclose(other->LogProbs(obs), lp));
}

// Swaps present slots a and b of one observation.
std::vector<float> SwapSlots(std::vector<float> o, int a, int b) {
  for (int i = 0; i < PolicyArch::kNeighbourSize; ++i)
    std::swap(o[PolicyArch::kNeighbourOffset + PolicyArch::kNeighbourSize * a + i],
              o[PolicyArch::kNeighbourOffset + PolicyArch::kNeighbourSize * b + i]);
  return o;
}

TEST(AttentionActorTest, NeighbourOrderChangesTheMlpButNotTheAttentionActor) {
  torch::manual_seed(12);
  std::mt19937_64 rng(2);
  const std::vector<float> o = Observation(3, rng);
  const std::vector<float> swapped = SwapSlots(o, 0, 2);
  auto max_diff = [&](const PolicyArch& arch) {
    const ActorPolicy p(PerturbedActor(arch)->Export(1));
    float a[kActions], b[kActions];
    p.LogProbs(o.data(), a);
    p.LogProbs(swapped.data(), b);
    float d = 0;
    for (int i = 0; i < kActions; ++i) d = std::max(d, std::abs(a[i] - b[i]));
    return d;
  };
  EXPECT_LT(max_diff(PolicyArch::Attention(kObs, kActions)), 1e-5);
  EXPECT_GT(max_diff(PolicyArch::Mlp(kObs, kActions)), 1e-3);  // where ROS of the actor acts
}

TEST(AttentionActorTest, AnActorOfTheOtherKindIsRefusedByName) {
  torch::manual_seed(13);
  const std::string attention_blob =
      EncodePolicyBlob(ActorNet(PolicyArch::Attention(kObs, kActions))->Export(1));
  StatusOr<PolicyWeights> w = DecodePolicyBlob(attention_blob, PolicyArch::Mlp(kObs, kActions));
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.status().message(),
            "policy blob: holds an attention policy (attention-tanh:40-64-32-11), expected an "
            "mlp policy (mlp-tanh:40-64-64-11)");
  const std::string mlp_blob = EncodePolicyBlob(ActorNet(PolicyArch::Mlp(kObs, kActions))->Export(1));
  w = DecodePolicyBlob(mlp_blob, PolicyArch::Attention(kObs, kActions));
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.status().message(),
            "policy blob: holds an mlp policy (mlp-tanh:40-64-64-11), expected an attention "
            "policy (attention-tanh:40-64-32-11)");
  EXPECT_TRUE(DecodePolicyBlob(attention_blob, PolicyArch::Attention(kObs, kActions)).ok());
}

TEST(ActorRosTest, ShufflesOnlyThePresentSlotsAndKeepsEachSlotWhole) {
  // Two of three slots present: slot contents 1.., 2..; slot 3 absent.
  std::vector<float> o(kObs, -1.0f);
  for (int s = 0; s < 3; ++s)
    for (int i = 0; i < 7; ++i)
      o[7 + 7 * s + i] = s < 2 ? (i == 6 ? 1.0f : 10.0f * (s + 1) + i) : 0.0f;
  std::mt19937_64 rng(3);
  int swapped = 0;
  for (int trial = 0; trial < 64; ++trial) {
    std::vector<float> x = o;
    ShuffleNeighbourSlots(x.data(), 1, kObs, rng);
    const bool same = std::equal(x.begin(), x.end(), o.begin());
    if (!same) {
      ++swapped;
      EXPECT_EQ(x, SwapSlots(o, 0, 1));  // the only other order of two slots
    }
  }
  // Fisher-Yates over 2 slots swaps with probability 1/2: 64 trials see both.
  EXPECT_GT(swapped, 0);
  EXPECT_LT(swapped, 64);
}

// n observations at once are shuffled as each alone, draw for draw (both
// engines' ROS of the actor goes through ApplyNeighbourSwaps over minibatch
// rows).  The control: some row past the first does change.
TEST(ActorRosTest, SeveralObservationsAreShuffledAsEachAlone) {
  constexpr int kRows = 6;
  std::vector<float> o(static_cast<size_t>(kRows) * kObs, -1.0f);
  for (int j = 0; j < kRows; ++j)  // three present slots, contents of their own
    for (int s = 0; s < 3; ++s)
      for (int i = 0; i < 7; ++i)
        o[j * kObs + 7 + 7 * s + i] = i == 6 ? 1.0f : 100.0f * j + 10.0f * (s + 1) + i;
  std::vector<float> together = o, alone = o;
  std::mt19937_64 rng_together(5), rng_alone(5);
  ShuffleNeighbourSlots(together.data(), kRows, kObs, rng_together);
  for (int j = 0; j < kRows; ++j)
    ShuffleNeighbourSlots(alone.data() + j * kObs, 1, kObs, rng_alone);
  EXPECT_EQ(together, alone);
  EXPECT_FALSE(std::equal(alone.begin() + kObs, alone.end(), o.begin() + kObs));
}

TEST(TagCriticOptionsTest, WithoutTheEgoSkipTheEgoActsOnlyThroughAttention) {
  torch::manual_seed(14);
  CriticInput in;
  in.ego = torch::randn({4, 12});
  in.neighbours = torch::randn({4, 3, 11});
  in.mask = torch::zeros({4, 3});
  in.mask.index_put_({torch::indexing::Slice(), 1}, 1.0);  // one node: alpha = 1 whatever the ego
  CriticInput other_ego = in;
  other_ego.ego = torch::randn({4, 12});
  for (bool skip : {false, true}) {
    TagCriticOptions o;
    o.ego_dim = 12;
    o.neighbour_dim = 11;
    o.ego_skip = skip;
    TagCriticImpl critic(o);
    const bool same = torch::allclose(critic.Forward(in, torch::Tensor()),
                                      critic.Forward(other_ego, torch::Tensor()));
    EXPECT_EQ(same, !skip) << "ego_skip " << skip;
  }
}

// One slot's StepRecord of E = 1, K = 2 with agent 1 alive but late.
rollout::StepRecord LateRecord(int obs_dim, int state_dim) {
  rollout::StepRecord rec;
  rollout::SizeStepRecord(rec, 1, 2, obs_dim, state_dim);
  std::fill(rec.obs.begin(), rec.obs.end(), 0.5f);
  std::fill(rec.global_state.begin(), rec.global_state.end(), 0.25f);
  std::fill(rec.mask.begin(), rec.mask.end(), 1.0f);
  rec.acted[1] = 0;
  return rec;
}

TEST(LateSampleTest, ALateAgentStaysAliveForTheCriticAndGivesNoLoss) {
  const int od = 5, sd = 7, T = 2;
  RolloutBuilder builder(CriticArch::kTag, T, 1, 2, od, sd);
  const rollout::StepRecord rec = LateRecord(od, sd);
  for (int t = 0; t <= T; ++t) builder.AddRow(t, 0, rec);
  const Rollout& r = builder.rollout();
  // Agent 1 at slot 0: alive (GAE's chain goes on), its ego is its own
  // observation, the state and its one-hot id, and it gave no action.
  EXPECT_EQ(r.alive[1], 1);
  EXPECT_EQ(r.acted[1], 0);
  EXPECT_EQ(r.acted[0], 1);
  EXPECT_EQ(r.ego_dim, od + sd + 2);
  const float* ego = &r.ego[1 * r.ego_dim];
  EXPECT_EQ(ego[0], 0.5f);
  EXPECT_EQ(ego[od], 0.25f);
  EXPECT_EQ(ego[od + sd], 0.0f);      // not agent 0
  EXPECT_EQ(ego[od + sd + 1], 1.0f);  // agent 1

  PpoConfig cfg;
  cfg.epochs = 1;
  MappoLearner learner(cfg, od, 3, r.ego_dim, r.slots, r.neighbour_dim, 0, 1);
  for (int64_t& a : builder.rollout().actions) a = 0;
  const UpdateStats st = learner.Update(builder.rollout(), 0.0);
  EXPECT_EQ(st.late_samples, T);  // agent 1 in both slots
  EXPECT_EQ(st.samples, T);       // agent 0 in both slots
  EXPECT_EQ(st.hover_share, 1.0);
}

TEST(CriticNeighboursTest, InRangeNarrowsTheMaskToTheRangeFlag) {
  const int od = 5, sd = 7;
  rollout::StepRecord rec = LateRecord(od, sd);
  const int nd = rollout::CriticGraphLayout::kNeighbourDim;
  // Agent 0's slots: the GBS (in range), agent 1 (alive, out of range).
  rec.neighbours[0 * nd + rollout::CriticGraphLayout::kInRange] = 1.0f;
  rec.neighbours[1 * nd + rollout::CriticGraphLayout::kInRange] = 0.0f;
  for (bool in_range : {false, true}) {
    RolloutBuilder builder(CriticArch::kTag, 1, 1, 2, od, sd, CriticView{.in_range = in_range});
    builder.AddRow(0, 0, rec);
    const Rollout& r = builder.rollout();
    EXPECT_EQ(r.mask[0], 1.0f);
    EXPECT_EQ(r.mask[1], in_range ? 0.0f : 1.0f) << "in_range " << in_range;
  }
}

TEST(DiagnosticsTest, ExplainedVarianceAndTheSlotsAfterAFailure) {
  // y = 1, 2, 3, 4; x = y + (0.5, -0.5, 0.5, -0.5): Var(y) = 1.25,
  // Var(y - x) = 0.25, so 1 - 0.25 / 1.25 = 0.8.
  const std::vector<float> y = {1, 2, 3, 4}, x = {1.5f, 1.5f, 3.5f, 3.5f};
  EXPECT_NEAR(ExplainedVariance(x, y, {0, 1, 2, 3}), 0.8, 1e-6);
  EXPECT_TRUE(std::isnan(ExplainedVariance(x, y, {2})));
  // T = 5, E = 2, K = 1: env 1's agent dies at slot 2; a window of 2 slots.
  std::vector<uint8_t> alive(6 * 2, 1);
  for (int t = 2; t <= 5; ++t) alive[t * 2 + 1] = 0;
  const std::vector<uint8_t> after = AfterFailureSlots(5, 2, 1, alive, 2);
  const std::vector<uint8_t> expected = {0, 0, 0, 0, 0, 1, 0, 1, 0, 0};
  EXPECT_EQ(after, expected);
}

TEST(DiagnosticsTest, MonteCarloReturnsAreTheDiscountedTeamRewardsToTheEnd) {
  // T = 3, E = 2, K = 2, gamma 0.5.  Env 0 rewards 1, 2, 3: G2 = 3,
  // G1 = 2 + 1.5 = 3.5, G0 = 1 + 1.75 = 2.75; env 1 rewards 4, 0, 8:
  // G2 = 8, G1 = 4, G0 = 6.  Every agent of a slot gets its env's return.
  const std::vector<float> rewards = {1, 4, 2, 0, 3, 8};  // [t * E + e]
  const std::vector<float> g = MonteCarloReturns(3, 2, 2, rewards, 0.5);
  const std::vector<float> expected = {2.75f, 2.75f, 6, 6, 3.5f, 3.5f, 4, 4, 3, 3, 8, 8};
  EXPECT_EQ(g, expected);
}

TEST(PpoSettingsTest, CriticAndTotalEpisodesAreNotSettings) {
  PpoConfig cfg;
  ConfigSchema s = PpoConfigSchema(cfg);
  // The method chooses the critic; the run's episodes are the annealing horizon.
  EXPECT_EQ(s.Override("critic=mlp").message(), "unknown config key 'critic'");
  EXPECT_EQ(s.Override("total_episodes=100").message(), "unknown config key 'total_episodes'");
  EXPECT_TRUE(s.Override("critic_neighbours=in_range").ok());
  EXPECT_EQ(cfg.critic_neighbours, CriticNeighbours::kInRange);
}

// The actor's architecture is read by name into an enum once; an unknown
// name is refused with the allowed ones, and the field keeps its value.
TEST(PpoSettingsTest, TheActorIsReadByNameIntoAnEnum) {
  PpoConfig cfg;
  ConfigSchema s = PpoConfigSchema(cfg);
  EXPECT_EQ(cfg.actor, ActorArch::kMlp);
  ASSERT_TRUE(s.Override("actor=attention").ok());
  EXPECT_EQ(cfg.actor, ActorArch::kAttention);
  EXPECT_EQ(s.Override("actor=transformer").message(),
            "config key 'actor': 'transformer' is not one of {mlp, attention}");
  EXPECT_EQ(cfg.actor, ActorArch::kAttention);
  ASSERT_TRUE(s.Override("actor=mlp").ok());
  EXPECT_EQ(cfg.actor, ActorArch::kMlp);
  EXPECT_EQ(Name(ActorArch::kAttention), "attention");
}

std::string ConfigOf(const std::string& method) {
  const fs::path dir =
      fs::temp_directory_path() / ("tag_cfg_" + std::to_string(::getpid()) + "_" + method);
  fs::remove_all(dir);
  envsim::SimConfig sim = *envsim::ScenarioPreset("urban");
  sim.episode.slots = 4;
  TrainerOptions opt;
  opt.method = method;
  opt.episodes = 1;
  opt.num_envs = 1;
  opt.run_dir = dir.string();
  PpoConfig ppo;
  ppo.epochs = 1;
  EXPECT_TRUE(Trainer(sim, opt, ppo, QmixConfig()).Run(nullptr).ok());
  std::ifstream in(dir / "config.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  fs::remove_all(dir);
  return ss.str();
}

TEST(RecordedSettingsTest, ConfigYamlNamesTheCriticTheMethodUses) {
  EXPECT_NE(ConfigOf("mlp-mappo").find("\n  critic: mlp  # from the method\n"), std::string::npos);
  EXPECT_NE(ConfigOf("tag-mappo").find("\n  critic: tag  # from the method\n"), std::string::npos);
}

}  // namespace
}  // namespace tag::learn
