// The critic variants of the attribution study: TA-GAT with its attention
// replaced by a mean (tag-mappo-mean), the MLP critic over the
// agent-specific state with normalised inputs (mlp-mappo-as).
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "services/learner/mappo/mappo.h"
#include "services/learner/mappo/rollout.h"
#include "services/learner/nets/networks.h"
#include "services/learner/run/session.h"

namespace tag::learn {
namespace {

namespace fs = std::filesystem;

TagCriticImpl MeanCritic(bool ego_skip, bool mean_pool, int ego_dim = 6, int hidden = 16) {
  TagCriticOptions o;
  o.ego_dim = ego_dim;
  o.neighbour_dim = 11;
  o.hidden = hidden;
  o.attn_dim = hidden / 2;
  o.ego_skip = ego_skip;
  o.mean_pool = mean_pool;
  return TagCriticImpl(o);
}

// Slots [A, B, A, B] all present pool to the mean of A and B, as [A, B]
// with the other two slots masked: a mean, not a sum.
TEST(MeanPoolTest, TheNeighboursPoolToTheirMean) {
  torch::manual_seed(3);
  TagCriticImpl critic = MeanCritic(true, true);
  const torch::Tensor a = torch::randn({11}), b = torch::randn({11});
  CriticInput dup, two;
  dup.ego = two.ego = torch::randn({1, 6});
  dup.neighbours = torch::stack({a, b, a, b}).unsqueeze(0);
  dup.mask = torch::ones({1, 4});
  two.neighbours = torch::stack({a, b, torch::randn({11}), torch::randn({11})}).unsqueeze(0);
  two.mask = torch::tensor({{1.0f, 1.0f, 0.0f, 0.0f}});
  const float v_dup = critic.Forward(dup, torch::Tensor()).item<float>();
  const float v_two = critic.Forward(two, torch::Tensor()).item<float>();
  EXPECT_NEAR(v_dup, v_two, 1e-6);
  // [A, A, A, B] weighs A three times: another mean, another value.
  CriticInput three = dup;
  three.neighbours = torch::stack({a, a, a, b}).unsqueeze(0);
  EXPECT_GT(std::abs(critic.Forward(three, torch::Tensor()).item<float>() - v_two), 1e-4);
  EXPECT_EQ(critic.named_parameters().find("w_q.weight"), nullptr);  // no query or key
  EXPECT_EQ(critic.named_parameters().find("w_k.weight"), nullptr);
}

// Without the ego skip the ego reaches the value only through the
// attention's query, so under the mean it does not reach it at all; under
// attention (the control) it does.
TEST(MeanPoolTest, WithoutTheEgoSkipTheMeanIgnoresTheEgo) {
  for (bool mean_pool : {true, false}) {
    torch::manual_seed(4);
    TagCriticImpl critic = MeanCritic(false, mean_pool);
    CriticInput in;
    in.ego = torch::randn({5, 6});
    in.neighbours = torch::randn({5, 4, 11});
    in.mask = torch::ones({5, 4});
    CriticInput other = in;
    other.ego = torch::randn({5, 6});
    const double diff =
        (critic.Forward(in, torch::Tensor()) - critic.Forward(other, torch::Tensor()))
            .abs()
            .max()
            .item<double>();
    if (mean_pool)
      EXPECT_EQ(diff, 0.0);
    else
      EXPECT_GT(diff, 1e-4);
  }
}

std::vector<torch::Tensor> Grads(torch::nn::Module& m) {
  std::vector<torch::Tensor> g;
  for (auto& p : m.parameters()) g.push_back(p.grad().clone());
  return g;
}

// The eigen engine's mean pooling against autograd, with a failed ego
// (every slot masked) among the rows.
TEST(MeanPoolTest, TheEigenPassMatchesAutograd) {
  for (bool ego_skip : {true, false}) {
    torch::manual_seed(ego_skip ? 21 : 22);
    const int B = 29, S = 4;
    TagCriticImpl critic = MeanCritic(ego_skip, true, 23, 64);
    CriticInput in;
    in.ego = torch::randn({B, 23});
    in.neighbours = torch::randn({B, S, 11});
    in.mask = (torch::rand({B, S}) > 0.3).to(torch::kFloat32);
    in.mask[3].zero_();
    const torch::Tensor target = torch::randn({B});
    for (auto& p : critic.parameters()) p.mutable_grad() = torch::zeros_like(p);
    const torch::Tensor loss = ValueLoss(critic.Forward(in, torch::Tensor()), target, 0.5);
    loss.backward();
    const std::vector<torch::Tensor> want = Grads(critic);
    for (auto& p : critic.parameters()) p.mutable_grad() = torch::zeros_like(p);
    BackpropWorkspace ws;
    const CriticLossStats st = TagCriticHuberBackward(
        critic.Params(), in.ego.data_ptr<float>(), in.neighbours.data_ptr<float>(),
        in.mask.data_ptr<float>(), B, S, target.data_ptr<float>(), 0.5, &ws);
    const std::vector<torch::Tensor> got = Grads(critic);
    ASSERT_EQ(want.size(), got.size());
    for (size_t i = 0; i < want.size(); ++i) {
      const double scale = want[i].abs().max().item<double>();
      // Without the ego skip the ego encoder (parameters 0, 1) reaches nothing.
      if (ego_skip || i >= 2) EXPECT_GT(scale, 0.0) << "parameter " << i << " got no gradient";
      EXPECT_LT((want[i] - got[i]).abs().max().item<double>(), 1e-4 * scale + 1e-9)
          << "parameter " << i << ", ego_skip " << ego_skip;
    }
    EXPECT_NEAR(st.value_loss, loss.item<double>(), 1e-5);
    // The entropy of the uniform weights over n present slots is log n.
    const torch::Tensor n = (in.mask > 0.5).sum(-1).to(torch::kFloat64);
    EXPECT_NEAR(st.attention_entropy, torch::log(n.clamp_min(1)).mean().item<double>(), 1e-5);
  }
}

// K = 3 agents, obs of 2 floats, the global state of 3 UAV blocks of 8, the
// GBS load and the 100-cell grid.  Agent k's agent-specific input starts
// with its own obs and UAV block, then agent k+1's, then k+2's (mod 3).
TEST(AgentSpecificStateTest, AgentKReadsItselfFirstAndTheOthersInTurn) {
  const int K = 3, od = 2, sd = rollout::GlobalStateLayout::Size(K);
  ASSERT_EQ(sd, 3 * 8 + 1 + 100);
  rollout::StepRecord rec;
  rollout::SizeStepRecord(rec, 1, K, od, sd);
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < od; ++j) rec.obs[k * od + j] = 10.0f * k + j;          // 0 1 | 10 11 | 20 21
  for (int i = 0; i < sd; ++i) rec.global_state[i] = 100.0f + i;             // block k: 100 + 8k ...
  for (bool agent_specific : {false, true}) {
    RolloutBuilder builder(CriticArch::kMlp, 1, 1, K, od, sd, CriticView{.agent_specific = agent_specific});
    builder.AddRow(0, 0, rec);
    const Rollout& r = builder.rollout();
    ASSERT_EQ(r.flat_dim, K * od + sd + K);
    const float* f = &r.flat[1 * r.flat_dim];  // agent 1, slot 0
    if (agent_specific) {
      EXPECT_EQ(std::vector<float>(f, f + K * od), (std::vector<float>{10, 11, 20, 21, 0, 1}));
      EXPECT_EQ(f[K * od + 0], 108.0f);   // agent 1's block first
      EXPECT_EQ(f[K * od + 8], 116.0f);   // then agent 2's
      EXPECT_EQ(f[K * od + 16], 100.0f);  // then agent 0's
    } else {
      EXPECT_EQ(std::vector<float>(f, f + K * od), (std::vector<float>{0, 1, 10, 11, 20, 21}));
      EXPECT_EQ(f[K * od + 0], 100.0f);
    }
    EXPECT_EQ(f[K * od + 24], 124.0f);        // the GBS load, in place
    EXPECT_EQ(f[K * od + sd - 1], 100.0f + sd - 1);
    EXPECT_EQ(std::vector<float>(f + K * od + sd, f + r.flat_dim), (std::vector<float>{0, 1, 0}));
  }
}

// Rows [1, 5] and [3, 5] from the prior (mean 0, var 1, count 1e-4): by
// hand, mean (1.99990, 4.99975), var (1.00020, 0.00130); so [1, 5] maps to
// (-0.99980, 0.0069) and a 6 in the second feature to 27.7, clipped to 10.
TEST(FeatureNormTest, NormalisesByTheRunningStatisticsAndClips) {
  FeatureNorm norm(2);
  const std::vector<float> x = {1, 5, 3, 5, 7, 7};
  const std::vector<uint8_t> use = {1, 1, 0};  // the third row is not counted
  norm.Update(x.data(), 3, use.data());
  EXPECT_NEAR(norm.mean[0], 1.99990, 1e-5);
  EXPECT_NEAR(norm.mean[1], 4.99975, 1e-5);
  EXPECT_NEAR(norm.var[0], 1.00020, 1e-5);
  EXPECT_NEAR(norm.var[1], 0.0012999, 1e-6);
  const std::vector<float> rows = {1, 5, 1, 6};
  std::vector<float> out(4);
  norm.Apply(rows.data(), 2, out.data());
  EXPECT_NEAR(out[0], -0.99980, 1e-4);
  EXPECT_NEAR(out[1], 0.0069, 1e-3);
  EXPECT_EQ(out[3], 10.0f);
}

// A random MLP-critic rollout of T slots, E = 2, K = 2 with flat inputs.
Rollout FlatRollout(int flat_dim, uint64_t seed) {
  Rollout r;
  r.obs_dim = 40;
  r.flat_dim = flat_dim;
  r.Resize(12, 2, 2);
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> n(0, 1);
  for (auto* v : {&r.obs, &r.flat, &r.rewards})
    for (auto& x : *v) x = n(rng);
  for (auto& x : r.alive) x = 1;
  for (auto& x : r.acted) x = 1;
  for (auto& x : r.log_probs) x = -2.4f;
  for (auto& a : r.actions) a = static_cast<int64_t>(rng() % 11);
  return r;
}

PpoConfig MlpAs(bool input_norm) {
  PpoConfig cfg;
  cfg.critic = CriticArch::kMlp;
  cfg.critic_state = CriticState::kAgentSpecific;
  cfg.critic_input_norm = input_norm;
  cfg.epochs = 2;
  cfg.minibatch = 16;
  return cfg;
}

// With normalised inputs the critic sees the same numbers whatever the
// inputs' units: a rollout whose features are x 1000 - 50 gives the same
// values after two updates.  Without normalisation (the control) it does not.
TEST(CriticInputNormTest, TheValuesDoNotDependOnTheInputsUnits) {
  for (bool input_norm : {true, false}) {
    const int fd = 9;
    std::vector<std::vector<float>> values;
    for (float scale : {1.0f, 1000.0f}) {
      MappoLearner m(MlpAs(input_norm), 40, 11, 0, 0, 0, fd, 7);
      Rollout last;
      for (int u = 0; u < 2; ++u) {
        Rollout r = FlatRollout(fd, 30 + u);
        for (float& x : r.flat) x = x * scale - (scale > 1 ? 50.0f : 0.0f);
        m.Update(r, 0.0);
        last = r;
      }
      values.push_back(m.Values(last));
    }
    double diff = 0;
    for (size_t i = 0; i < values[0].size(); ++i)
      diff = std::max(diff, static_cast<double>(std::abs(values[0][i] - values[1][i])));
    if (input_norm)
      EXPECT_LT(diff, 1e-3);
    else
      EXPECT_GT(diff, 0.1);
  }
}

// The input statistics are part of a checkpoint: a learner loaded from it
// gives the same values; a checkpoint of the plain MLP critic is refused by
// one with normalised inputs, naming both.
TEST(CriticInputNormTest, ACheckpointKeepsTheStatisticsAndNamesTheVariant) {
  const fs::path dir = fs::temp_directory_path() / ("tag_critic_variant_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const int fd = 9;
  MappoLearner a(MlpAs(true), 40, 11, 0, 0, 0, fd, 7);
  const Rollout r = FlatRollout(fd, 40);
  Rollout scaled = r;
  for (float& x : scaled.flat) x = 30.0f * x + 4.0f;
  a.Update(scaled, 0.0);
  a.Save((dir / "a.pt").string());
  MappoLearner b(MlpAs(true), 40, 11, 0, 0, 0, fd, 8);
  b.Load((dir / "a.pt").string());
  EXPECT_EQ(a.Values(scaled), b.Values(scaled));
  // And they go on alike: the statistics' count weighs the next rollout.
  Rollout next = FlatRollout(fd, 41);
  for (float& x : next.flat) x = 5.0f * x - 2.0f;
  a.Update(next, 0.5);
  b.Update(next, 0.5);
  EXPECT_EQ(a.Values(next), b.Values(next));

  PpoConfig plain;
  plain.critic = CriticArch::kMlp;
  MappoLearner c(plain, 40, 11, 0, 0, 0, fd, 9);
  c.Save((dir / "plain.pt").string());
  try {
    b.Load((dir / "plain.pt").string());
    ADD_FAILURE() << "a plain MLP critic's checkpoint was loaded";
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("holds a critic 'mlp', not 'mlp state=agent_specific input_norm'"),
              std::string::npos)
        << e.what();
  }
  fs::remove_all(dir);
}

TEST(CriticSettingsTest, ASettingOfTheOtherCriticIsRefusedByName) {
  PpoConfig tag;
  tag.critic = CriticArch::kTag;
  EXPECT_TRUE(CheckCriticSettings(tag).ok());
  tag.critic_state = CriticState::kAgentSpecific;
  EXPECT_EQ(CheckCriticSettings(tag).message(),
            "ppo.critic_state=agent_specific is a setting of the MLP critic (mlp-mappo), not of "
            "tag-mappo");
  PpoConfig mlp;
  mlp.critic = CriticArch::kMlp;
  mlp.critic_input_norm = true;
  mlp.critic_state = CriticState::kAgentSpecific;
  EXPECT_TRUE(CheckCriticSettings(mlp).ok());
  mlp.critic_pool = CriticPool::kMean;
  EXPECT_EQ(CheckCriticSettings(mlp).message(),
            "ppo.critic_pool=mean is a setting of the TA-GAT critic (tag-mappo), not of mlp-mappo");
}

}  // namespace
}  // namespace tag::learn
