// QMIX: the monotonic, masked mixer, the episode replay and the learning step.
#include <gtest/gtest.h>

#include "services/learner/qmix/qmix.h"

namespace tag::learn {
namespace {

constexpr int kAgents = 4, kStateDim = 12, kObsDim = 6, kActions = 5;

QmixMixer MakeMixer() {
  torch::manual_seed(11);
  return QmixMixer(kAgents, kStateDim, 8, 16);
}

TEST(QmixMixerTest, MixingWeightsAreNonNegative) {
  QmixMixer mixer = MakeMixer();
  const torch::Tensor state = torch::randn({256, kStateDim}) * 3;
  EXPECT_GE(mixer->FirstLayerWeights(state).min().item<float>(), 0.0f);
  EXPECT_GE(mixer->SecondLayerWeights(state).min().item<float>(), 0.0f);
}

TEST(QmixMixerTest, AHigherAgentQNeverLowersQtot) {
  QmixMixer mixer = MakeMixer();
  torch::NoGradGuard no_grad;
  const int B = 512;
  const torch::Tensor state = torch::randn({B, kStateDim}) * 3;
  const torch::Tensor alive = torch::ones({B, kAgents});
  const torch::Tensor q = torch::randn({B, kAgents}) * 5;
  const torch::Tensor base = mixer->forward(q, alive, state);
  for (int k = 0; k < kAgents; ++k) {
    for (double step : {1e-3, 0.5, 10.0}) {
      torch::Tensor higher = q.clone();
      higher.select(1, k).add_(step);
      const torch::Tensor diff = mixer->forward(higher, alive, state) - base;
      EXPECT_GE(diff.min().item<float>(), -1e-5f) << "agent " << k << " step " << step;
    }
  }
}

TEST(QmixMixerTest, GradientWithRespectToEachAgentQIsNonNegative) {
  QmixMixer mixer = MakeMixer();
  const torch::Tensor state = torch::randn({128, kStateDim});
  const torch::Tensor q = torch::randn({128, kAgents}).requires_grad_(true);
  mixer->forward(q, torch::ones({128, kAgents}), state).sum().backward();
  EXPECT_GE(q.grad().min().item<float>(), 0.0f);
  EXPECT_GT(q.grad().max().item<float>(), 0.0f);  // and it is not trivially zero
}

TEST(QmixMixerTest, MaskedAgentsAreIgnored) {
  QmixMixer mixer = MakeMixer();
  const int B = 64;
  const torch::Tensor state = torch::randn({B, kStateDim});
  torch::Tensor alive = torch::ones({B, kAgents});
  alive.select(1, 2).zero_();  // agent 2 has failed
  const torch::Tensor q = torch::randn({B, kAgents});
  torch::Tensor other = q.clone();
  other.select(1, 2).copy_(torch::randn({B}) * 100);
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(mixer->forward(q, alive, state), mixer->forward(other, alive, state)));
  // ... while an alive agent's Q does matter.
  torch::Tensor moved = q.clone();
  moved.select(1, 1).add_(50);
  EXPECT_FALSE(torch::equal(mixer->forward(q, alive, state), mixer->forward(moved, alive, state)));
}

TEST(QmixMixerTest, MaskedAgentGetsNoGradient) {
  QmixMixer mixer = MakeMixer();
  torch::Tensor alive = torch::ones({32, kAgents});
  alive.select(1, 0).zero_();
  const torch::Tensor q = torch::randn({32, kAgents}).requires_grad_(true);
  mixer->forward(q, alive, torch::randn({32, kStateDim})).sum().backward();
  EXPECT_EQ(q.grad().select(1, 0).abs().max().item<float>(), 0.0f);
}

// A record of `envs` environments whose every value encodes (episode tag, slot).
rollout::StepRecord Record(int envs, float tag, int t) {
  rollout::StepRecord rec;
  rollout::SizeStepRecord(rec, envs, kAgents, kObsDim, kStateDim);
  for (int e = 0; e < envs; ++e) {
    const float v = 1000 * (tag + e) + t;
    for (int i = 0; i < kAgents * kObsDim; ++i) rec.obs[e * kAgents * kObsDim + i] = v;
    for (int i = 0; i < kStateDim; ++i) rec.global_state[e * kStateDim + i] = v;
    rec.rewards[e] = v;
    for (int k = 0; k < kAgents; ++k) rec.actions[e * kAgents + k] = (t + k) % kActions;
  }
  rec.alive[0] = t < 3 ? 1 : 0;  // env 0, agent 0 fails at slot 3
  return rec;
}

TEST(EpisodeReplayTest, TransitionsPairEachSlotWithTheNextOfTheSameEpisode) {
  const int T = 5;
  EpisodeReplay replay(3, T, kAgents, kObsDim, kStateDim);
  std::mt19937_64 rng(3);
  float tag = 0;
  for (int round = 0; round < 4; ++round, tag += 10) {  // 8 episodes into 3 slots
    replay.BeginEpisodes(2);
    for (int t = 0; t <= T; ++t) replay.AddRow(t, 0, Record(2, tag, t));
    EXPECT_EQ(replay.episodes(), std::min(3, 2 * (round + 1)));
    const TransitionBatch b = replay.Sample(200, rng);
    const torch::Tensor obs = b.obs.select(2, 0).select(1, 0);
    const torch::Tensor next = b.next_obs.select(2, 0).select(1, 0);
    EXPECT_TRUE(torch::equal(next, obs + 1));                 // same episode, next slot
    EXPECT_TRUE(torch::equal(b.reward, b.state.select(1, 0)));  // reward of slot t
    EXPECT_LE((obs.fmod(1000)).max().item<float>(), T - 1.0f);  // never the bootstrap row
    // Only the 3 newest complete episodes are sampled.
    const float oldest = 1000 * (tag - 10 + 1);
    EXPECT_GE(obs.min().item<float>(), round == 0 ? 0.0f : oldest);
  }
}

TEST(EpisodeReplayTest, EpisodesOfSeveralEnvsimsCountOnceAllAreComplete) {
  const int T = 3;
  EpisodeReplay replay(8, T, kAgents, kObsDim, kStateDim);
  replay.BeginEpisodes(4);  // two envsims of two environments each
  for (int t = 0; t <= T; ++t) replay.AddRow(t, 2, Record(2, 20, t));
  EXPECT_EQ(replay.episodes(), 0);  // the first envsim has not finished yet
  for (int t = 0; t <= T; ++t) replay.AddRow(t, 0, Record(2, 0, t));
  EXPECT_EQ(replay.episodes(), 4);
  std::mt19937_64 rng(1);
  const TransitionBatch b = replay.Sample(400, rng);
  const torch::Tensor obs = b.obs.select(2, 0).select(1, 0);
  // Environments 0..3 hold tags 0, 1 (first envsim) and 20, 21 (second).
  const torch::Tensor episode_tag = torch::floor(obs / 1000);
  for (float tag : {0.0f, 1.0f, 20.0f, 21.0f})
    EXPECT_TRUE((episode_tag == tag).any().item<bool>()) << tag;
  EXPECT_TRUE(torch::equal(b.next_obs.select(2, 0).select(1, 0), obs + 1));
}

TEST(QmixLearnerTest, LearnsAnAdditiveBandit) {
  // One-step game (gamma 0): each agent earns 1 for action 3.  The decomposed
  // greedy policy must pick 3 everywhere.
  QmixConfig cfg;
  cfg.gamma = 0;
  cfg.batch_size = 64;
  cfg.warmup_episodes = 1;
  cfg.lr = 3e-3;
  const int T = 16;
  QmixLearner learner(cfg, kAgents, kObsDim, kActions, kStateDim, T, 5);
  std::mt19937_64 rng(9);
  std::uniform_int_distribution<int> pick(0, kActions - 1);
  std::normal_distribution<float> noise;
  for (int ep = 0; ep < 8; ++ep) {
    learner.replay().BeginEpisodes(1);
    for (int t = 0; t <= T; ++t) {
      rollout::StepRecord rec = Record(1, 0, t);
      for (float& x : rec.obs) x = noise(rng);
      for (float& x : rec.global_state) x = noise(rng);
      rec.alive.assign(kAgents, 1);
      float r = 0;
      for (int k = 0; k < kAgents; ++k) {
        rec.actions[k] = pick(rng);
        r += rec.actions[k] == 3 ? 1.0f : 0.0f;
      }
      rec.rewards[0] = r;
      learner.replay().AddRow(t, 0, rec);
    }
  }
  const QmixStats first = learner.Train(1);
  QmixStats last;
  for (int i = 0; i < 40; ++i) last = learner.Train(10);
  EXPECT_LT(last.loss, first.loss);
  EXPECT_EQ(learner.policy_version(), 41u);
  ActorPolicy policy(learner.ExportPolicy());
  int hits = 0;
  std::vector<float> obs(kObsDim);
  float lp = 0;
  for (int i = 0; i < 100; ++i) {
    for (float& x : obs) x = noise(rng);
    hits += policy.Greedy(obs.data(), &lp) == 3;
  }
  EXPECT_GT(hits, 90);
}

TEST(QmixLearnerTest, EpsilonAnnealsLinearlyThenHolds) {
  QmixConfig cfg;
  cfg.epsilon_start = 1.0;
  cfg.epsilon_end = 0.1;
  cfg.epsilon_anneal_share = 0.5;
  QmixLearner learner(cfg, kAgents, kObsDim, kActions, kStateDim, 4, 1);
  EXPECT_DOUBLE_EQ(learner.Epsilon(0.0), 1.0);
  EXPECT_NEAR(learner.Epsilon(0.25), 0.55, 1e-12);
  EXPECT_DOUBLE_EQ(learner.Epsilon(0.5), 0.1);
  EXPECT_DOUBLE_EQ(learner.Epsilon(0.9), 0.1);
}

}  // namespace
}  // namespace tag::learn
