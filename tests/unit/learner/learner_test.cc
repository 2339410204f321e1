// The learning core: networks, GAE, PPO losses, the update, checkpoints.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "services/envsim/env/network_env.h"
#include "services/learner/mappo/gae.h"
#include "services/learner/mappo/mappo.h"
#include "services/learner/nets/networks.h"
#include "services/learner/run/critic_test.h"
#include "services/learner/run/trainer.h"

namespace tag::learn {
namespace {

namespace fs = std::filesystem;

TEST(ActorNetTest, EigenPolicyMatchesTorch) {
  torch::manual_seed(1);
  const PolicyArch arch = PolicyArch::Mlp(40, 11);
  ActorNet net(arch);
  {  // move away from the near-uniform start so the test means something
    torch::NoGradGuard g;
    for (auto& p : net->parameters()) p.add_(torch::randn_like(p) * 0.3);
  }
  const ActorPolicy policy(net->Export(5));
  const torch::Tensor obs = torch::randn({16, 40});
  const torch::Tensor lp = net->LogProbs(obs).contiguous();
  for (int b = 0; b < 16; ++b) {
    float out[11];
    policy.LogProbs(obs[b].contiguous().data_ptr<float>(), out);
    for (int a = 0; a < 11; ++a) EXPECT_NEAR(out[a], lp[b][a].item<float>(), 1e-5);
  }
  // Import is the inverse of Export.
  ActorNet other(arch);
  other->Import(policy.weights());
  EXPECT_TRUE(torch::allclose(other->LogProbs(obs), lp));
}

class TagCriticTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::manual_seed(2);
    TagCriticOptions o;
    o.ego_dim = 12;
    critic_ = std::make_shared<TagCriticImpl>(o);
    in_.ego = torch::randn({8, 12});
    in_.neighbours = torch::randn({8, 4, 10});
    in_.mask = torch::ones({8, 4});
    in_.mask.index_put_({torch::indexing::Slice(), 3}, 0.0);  // slot 3 absent
  }
  std::shared_ptr<TagCriticImpl> critic_;
  CriticInput in_;
};

TEST_F(TagCriticTest, PermutationOfNeighboursLeavesTheValue) {
  const torch::Tensor v = critic_->Forward(in_, torch::Tensor());
  const torch::Tensor perm = torch::stack({torch::tensor({2, 0, 3, 1}), torch::tensor({3, 2, 1, 0}),
                                           torch::tensor({1, 3, 0, 2}), torch::tensor({0, 1, 2, 3}),
                                           torch::tensor({2, 3, 1, 0}), torch::tensor({1, 0, 3, 2}),
                                           torch::tensor({3, 0, 2, 1}), torch::tensor({0, 2, 1, 3})});
  const torch::Tensor shuffled = critic_->Forward(in_, perm);
  EXPECT_TRUE(torch::allclose(v, shuffled, 1e-5, 1e-5));
  // Permuting the inputs themselves (as envsim would order them differently) too.
  CriticInput p = in_;
  p.neighbours = in_.neighbours.index_select(1, torch::tensor({3, 1, 0, 2}));
  p.mask = in_.mask.index_select(1, torch::tensor({3, 1, 0, 2}));
  EXPECT_TRUE(torch::allclose(v, critic_->Forward(p, torch::Tensor()), 1e-5, 1e-5));
}

TEST_F(TagCriticTest, MaskedNeighbourHasNoEffect) {
  const torch::Tensor v = critic_->Forward(in_, torch::Tensor());
  CriticInput changed = in_;
  changed.neighbours = in_.neighbours.clone();
  changed.neighbours.index_put_({torch::indexing::Slice(), 3}, torch::randn({8, 10}) * 100);
  EXPECT_TRUE(torch::equal(v, critic_->Forward(changed, torch::Tensor())));
  EXPECT_TRUE(torch::allclose(critic_->last_attention().select(1, 3), torch::zeros({8})));
  // Unmasking it does change the value: the mask is what hides it.
  changed.mask = torch::ones({8, 4});
  EXPECT_FALSE(torch::allclose(v, critic_->Forward(changed, torch::Tensor())));
}

TEST_F(TagCriticTest, GradientReachesEveryParameter) {
  critic_->Forward(in_, torch::Tensor()).sum().backward();
  for (const auto& p : critic_->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
  }
}

TEST(MlpCriticTest, GradientReachesEveryParameter) {
  torch::manual_seed(3);
  MlpCriticImpl critic(20);
  CriticInput in;
  in.flat = torch::randn({6, 20});
  critic.Forward(in, torch::Tensor()).sum().backward();
  for (const auto& p : critic.named_parameters())
    EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
}

TEST(GaeTest, HandComputedTwoSlots) {
  // T = 2, E = 1, K = 1; gamma 0.5, lambda 0.5.
  const float rewards[2] = {1.0f, 2.0f};
  const float values[3] = {0.5f, 1.0f, 4.0f};  // V_0, V_1, bootstrap V_2
  const uint8_t alive[3] = {1, 1, 1};
  float adv[2], ret[2];
  ComputeGae(2, 1, 1, rewards, values, alive, 0.5f, 0.5f, adv, ret);
  // delta_1 = 2 + 0.5 * 4 - 1 = 3;  A_1 = 3
  // delta_0 = 1 + 0.5 * 1 - 0.5 = 1;  A_0 = 1 + 0.25 * 3 = 1.75
  EXPECT_FLOAT_EQ(adv[1], 3.0f);
  EXPECT_FLOAT_EQ(adv[0], 1.75f);
  EXPECT_FLOAT_EQ(ret[0], 2.25f);
  EXPECT_FLOAT_EQ(ret[1], 4.0f);
}

TEST(GaeTest, DeathMasking) {
  // T = 3, E = 1, K = 2: agent 1 fails at slot 1 (acts at slot 0 only).
  const float rewards[3] = {1.0f, 1.0f, 1.0f};
  const float values[8] = {0.0f, 0.0f,   // t = 0
                           2.0f, 9.0f,   // t = 1 (agent 1's value is ignored: dead)
                           2.0f, 9.0f,   // t = 2
                           2.0f, 9.0f};  // t = 3 bootstrap
  const uint8_t alive[8] = {1, 1, 1, 0, 1, 0, 1, 0};
  float adv[6], ret[6];
  ComputeGae(3, 1, 2, rewards, values, alive, 1.0f, 1.0f, adv, ret);
  // Dead slots give nothing.
  EXPECT_EQ(adv[3], 0.0f);
  EXPECT_EQ(adv[5], 0.0f);
  // Agent 1 bootstraps from the survivors' mean at t = 1 (agent 0: 2), and
  // its chain ends there: A = 1 + 2 - 0 = 3.
  EXPECT_FLOAT_EQ(adv[1], 3.0f);
  // Agent 0: deltas 1+2-0 = 3, 1+2-2 = 1, 1+2-2 = 1; A_0 = 5.
  EXPECT_FLOAT_EQ(adv[0], 5.0f);
}

TEST(PpoLossTest, HandComputedClip) {
  // ratios e^0.5 = 1.6487 (clipped to 1.2 for A > 0), e^-0.5 = 0.6065 (A < 0:
  // min(0.6065 * -1, 0.8 * -1) = -0.8), 1 (A = 2).
  const torch::Tensor old_lp = torch::tensor({0.0f, 0.0f, -1.0f});
  const torch::Tensor new_lp = torch::tensor({0.5f, -0.5f, -1.0f});
  const torch::Tensor adv = torch::tensor({1.0f, -1.0f, 2.0f});
  const double loss = PpoClipLoss(new_lp, old_lp, adv, 0.2).item<double>();
  EXPECT_NEAR(loss, -(1.2 - 0.8 + 2.0) / 3.0, 1e-6);
}

TEST(ValueLossTest, HuberWithThePapersDeltaTwo) {
  // The loss MappoLearner::Update minimises for the critic.
  const torch::Tensor v = torch::tensor({0.0f, 0.0f, 3.0f});
  const torch::Tensor y = torch::tensor({1.0f, 5.0f, -1.0f});
  // 0.5 * 1^2 = 0.5 (quadratic); 2 * (5 - 1) = 8 and 2 * (4 - 1) = 6
  // (linear beyond delta = 2): mean 14.5 / 3.
  EXPECT_NEAR(ValueLoss(v, y, 2.0).item<double>(), 14.5 / 3.0, 1e-6);
  // delta 1: 0.5, 1 * (5 - 0.5) = 4.5 and 1 * (4 - 0.5) = 3.5.
  EXPECT_NEAR(ValueLoss(v, y, 1.0).item<double>(), 8.5 / 3.0, 1e-6);
}

TEST(MappoLearnerTest, LearnsABandit) {
  // One agent, gamma 0: reward 1 for action 3, else 0.  PPO must find it.
  PpoConfig cfg;
  cfg.critic = CriticArch::kMlp;
  cfg.gamma = 0.0;
  cfg.actor_lr = 3e-3;
  cfg.entropy_start = cfg.entropy_end = 0.0;
  cfg.anneal_lr = false;
  cfg.epochs = 4;
  cfg.minibatch = 64;
  cfg.actor_hidden = 16;
  MappoLearner learner(cfg, 4, 5, 0, 0, 0, 4, 11);
  std::mt19937_64 rng(5);
  std::normal_distribution<float> noise(0.0f, 1.0f);
  Rollout r;
  r.obs_dim = 4;
  r.flat_dim = 4;
  double p3 = 0;
  for (int it = 0; it < 30; ++it) {
    r.Resize(64, 1, 1);
    ActorPolicy policy(learner.ExportPolicy());
    int hits = 0;
    for (int t = 0; t < 64; ++t) {
      for (int d = 0; d < 4; ++d) r.obs[t * 4 + d] = r.flat[t * 4 + d] = noise(rng);
      float lp;
      const int a = policy.Sample(&r.obs[t * 4], rng, &lp);
      r.actions[t] = a;
      r.log_probs[t] = lp;
      r.rewards[t] = a == 3 ? 1.0f : 0.0f;
      r.alive[t] = 1;
      r.acted[t] = 1;
      hits += a == 3;
    }
    r.alive[64] = 1;
    learner.Update(r, 0.0);
    p3 = hits / 64.0;
  }
  EXPECT_GT(p3, 0.8);
  EXPECT_EQ(learner.policy_version(), 30u);
}

std::vector<std::string> MetricsRows(const fs::path& dir) {
  std::ifstream in(dir / "metrics.csv");
  std::vector<std::string> rows;
  for (std::string l; std::getline(in, l);) {
    // Drop wall_time_s (column 15), which differs between runs.
    std::vector<std::string> cols;
    std::stringstream ss(l);
    for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
    if (cols.size() > 14) cols.erase(cols.begin() + 14);
    std::string joined;
    for (auto& c : cols) joined += c + ",";
    rows.push_back(joined);
  }
  return rows;
}

void TrainTiny(const std::string& method, const fs::path& dir, int stop_after,
               int64_t stop_at_episodes = 0, int checkpoint_every = 1, int snapshots = 10) {
  envsim::SimConfig sim = *envsim::ScenarioPreset("urban");
  sim.episode.slots = 20;
  sim.failure.earliest_slot = 5;
  sim.failure.latest_slot = 15;
  TrainerOptions opt;
  opt.method = method;
  opt.episodes = 8;
  opt.num_envs = 2;
  opt.seed = 4;
  opt.run_dir = dir.string();
  opt.checkpoint_every = checkpoint_every;
  opt.stop_after_updates = stop_after;
  opt.stop_at_episodes = stop_at_episodes;
  opt.snapshots = snapshots;
  QmixConfig qmix;
  qmix.gradient_steps = 3;
  qmix.batch_size = 32;
  qmix.warmup_episodes = 2;
  qmix.replay_episodes = 6;  // wraps around during the run
  PpoConfig ppo;
  ppo.epochs = 2;
  ppo.minibatch = 32;
  Trainer trainer(sim, opt, ppo, qmix);
  ASSERT_TRUE(trainer.Run(nullptr).ok());
}

class ResumeTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ResumeTest, ResumedRunEqualsUninterruptedRun) {
  const fs::path base = fs::temp_directory_path() / ("tag_resume_" + std::to_string(::getpid()) +
                                                     "_" + GetParam());
  fs::remove_all(base);
  TrainTiny(GetParam(), base / "whole", -1);
  TrainTiny(GetParam(), base / "cut", 2);  // stops after 2 of 4 updates
  EXPECT_EQ(MetricsRows(base / "cut").size(), 1u + 4u);
  // The rows before the checkpoint, wall time included, as the first start wrote them.
  auto whole_lines = [](const fs::path& p) {
    std::ifstream in(p);
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    return lines;
  };
  const std::vector<std::string> before = whole_lines(base / "cut" / "metrics.csv");
  // A stale row past the checkpoint (as if killed after writing it) is dropped on resume.
  std::ofstream(base / "cut" / "metrics.csv", std::ios::app)
      << "4,tag-mappo,urban,standard,4,0,0,0,0,0,0,0,4,2,0,20,0,0\n";
  // And train.csv's row of an update the checkpoint does not hold (killed
  // between writing it and the checkpoint): dropped too, not kept twice.
  std::ofstream(base / "cut" / "train.csv", std::ios::app) << "3,6,3,stale\n";
  TrainTiny(GetParam(), base / "cut", -1);  // resumes
  // It resumed from the checkpoint at episode 4: the rows before it are the
  // first start's, byte for byte (a restart from scratch rewrites them with
  // other wall times), and the run went on from there.
  const std::vector<std::string> after = whole_lines(base / "cut" / "metrics.csv");
  ASSERT_EQ(after.size(), 1u + 8u);
  EXPECT_EQ(std::vector<std::string>(after.begin(), after.begin() + 5), before);
  const auto whole = MetricsRows(base / "whole");
  const auto cut = MetricsRows(base / "cut");
  ASSERT_EQ(whole.size(), 1u + 8u);
  EXPECT_EQ(whole, cut);
  std::vector<std::string> updates;
  for (const std::string& l : whole_lines(base / "cut" / "train.csv"))
    updates.push_back(l.substr(0, l.find(',')));
  EXPECT_EQ(updates, (std::vector<std::string>{"update", "1", "2", "3", "4"}));
  // The weights too: the optimiser's state and the random streams were restored.
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  const std::string weights = slurp(base / "whole" / "policy.tagw");
  EXPECT_GT(weights.size(), 1000u);
  EXPECT_TRUE(weights == slurp(base / "cut" / "policy.tagw")) << "final weights differ";
  fs::remove_all(base);
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A rung of a tuning search: stopped at 4 of 8 episodes (update 2, between
// checkpoints: every 4 updates), then the same run continued, equals the run
// in one go; and the evaluation points (4 of them: episodes 2, 4, 6, 8) are
// kept as policies/policy-<episodes>.tagw, the last equal to policy.tagw.
TEST_P(ResumeTest, ARunStoppedAtARungAndContinuedEqualsOneInOneGo) {
  const fs::path base = fs::temp_directory_path() / ("tag_rung_" + std::to_string(::getpid()) +
                                                     "_" + GetParam());
  fs::remove_all(base);
  TrainTiny(GetParam(), base / "whole", -1, 0, 4, 4);
  TrainTiny(GetParam(), base / "rung", -1, 4, 4, 4);
  EXPECT_EQ(MetricsRows(base / "rung").size(), 1u + 4u);
  EXPECT_TRUE(fs::exists(base / "rung" / "checkpoints" / "ckpt-4.pt"));
  EXPECT_FALSE(fs::exists(base / "rung" / "policies" / "policy-6.tagw"));
  TrainTiny(GetParam(), base / "rung", -1, 0, 4, 4);  // goes on to the end
  EXPECT_EQ(MetricsRows(base / "whole"), MetricsRows(base / "rung"));
  for (int ep : {2, 4, 6, 8}) {
    const std::string name = "policy-" + std::to_string(ep) + ".tagw";
    const std::string w = Slurp(base / "whole" / "policies" / name);
    EXPECT_GT(w.size(), 1000u) << name;
    EXPECT_TRUE(w == Slurp(base / "rung" / "policies" / name)) << name << " differs";
  }
  EXPECT_TRUE(Slurp(base / "whole" / "policies" / "policy-8.tagw") ==
              Slurp(base / "whole" / "policy.tagw"));
  EXPECT_FALSE(Slurp(base / "whole" / "policies" / "policy-2.tagw") ==
               Slurp(base / "whole" / "policy.tagw"));
  fs::remove_all(base);
}

// The critic tests' setting: a tiny policy trained into `dir`, and 20-slot
// urban episodes with a failure in every one, in slots 5..10.
envsim::SimConfig CriticTestSetting(const fs::path& dir) {
  fs::remove_all(dir);
  TrainTiny("tag-mappo", dir, -1);
  envsim::SimConfig sim = *envsim::ScenarioPreset("urban");
  sim.episode.slots = 20;
  sim.failure.mode = envsim::FailureMode::kRandom;
  sim.failure.probability = 1;
  sim.failure.earliest_slot = 5;
  sim.failure.latest_slot = 10;
  return sim;
}

// The offline critic test on a tiny trained policy: every critic scores the
// same held-out samples (a failure in every episode gives slots after it), a
// critic fitted for 300 steps explains more of the return than one fitted for
// 1 (the control that the fit does something), and a bad name is refused.
TEST(CriticTest, FitsEveryCriticOnTheSameEpisodesAndScoresHeldOutOnes) {
  const fs::path dir = fs::temp_directory_path() / ("tag_critic_test_" + std::to_string(::getpid()));
  const envsim::SimConfig sim = CriticTestSetting(dir);
  CriticTestOptions opt;
  opt.policy_file = (dir / "policy.tagw").string();
  opt.episodes = 16;
  opt.num_envs = 4;
  opt.held_out = 0.25;
  opt.minibatch = 64;
  opt.critics = {"tag", "mlp", "mlp-w8"};
  opt.steps = 300;
  opt.validation = 0;  // exactly 300 steps on all 3 fitting iterations
  StatusOr<std::vector<CriticTestResult>> fitted = RunCriticTest(sim, opt, PpoConfig{});
  ASSERT_TRUE(fitted.ok()) << fitted.status().message();
  ASSERT_EQ(fitted->size(), 3u);
  // 16 episodes = 4 iterations: 3 fit, 1 held out; 20 slots x 4 envs x 4 UAVs,
  // less the dead UAVs' slots.
  for (const CriticTestResult& r : *fitted) {
    EXPECT_EQ(r.test_samples, (*fitted)[0].test_samples) << r.critic;
    EXPECT_EQ(r.train_samples, (*fitted)[0].train_samples) << r.critic;
    EXPECT_LT(r.test_samples, 20 * 4 * 4);
    EXPECT_GT(r.test_samples_after_failure, 0);
  }
  EXPECT_GT((*fitted)[0].train_samples, 2 * (*fitted)[0].test_samples);
  EXPECT_EQ((*fitted)[2].critic_hidden, 8);
  opt.critics = {"mlp"};
  opt.steps = 1;
  StatusOr<std::vector<CriticTestResult>> barely = RunCriticTest(sim, opt, PpoConfig{});
  ASSERT_TRUE(barely.ok());
  EXPECT_GT((*fitted)[1].explained_variance, (*barely)[0].explained_variance + 0.1);
  opt.critics = {"cnn"};
  EXPECT_EQ(RunCriticTest(sim, opt, PpoConfig{}).status().message(),
            "critic 'cnn' is not tag, mlp or mlp-w<width 4..4096>");
  fs::remove_all(dir);
}

// Early stopping: the fit stops `patience` checks after the best validation
// score, and the critic tested is the best check's: a second fit that simply
// ends at that step (the same batches, drawn before any check) scores the
// same held-out explained variance, to the last bit.
TEST(CriticTest, EarlyStoppingTestsTheCriticOfTheBestCheck) {
  const fs::path dir = fs::temp_directory_path() / ("tag_critic_stop_" + std::to_string(::getpid()));
  const envsim::SimConfig sim = CriticTestSetting(dir);
  CriticTestOptions opt;
  opt.policy_file = (dir / "policy.tagw").string();
  opt.episodes = 24;  // 6 iterations: 3 fit, 1 validates, 2 held out
  opt.num_envs = 4;
  opt.held_out = 0.25;
  opt.validation = 0.25;
  opt.minibatch = 64;
  opt.critics = {"mlp"};
  opt.steps = 3000;
  opt.check_every = 20;
  opt.patience = 3;
  StatusOr<std::vector<CriticTestResult>> stopped = RunCriticTest(sim, opt, PpoConfig{});
  ASSERT_TRUE(stopped.ok()) << stopped.status().message();
  const CriticTestResult& s = (*stopped)[0];
  ASSERT_LT(s.steps_run, opt.steps) << "three fitting iterations are overfitted long before 3000 steps";
  EXPECT_EQ(s.steps % opt.check_every, 0);
  EXPECT_EQ(s.steps_run, s.steps + opt.patience * opt.check_every);
  EXPECT_GT(s.validation_samples, 0);
  EXPECT_GT(s.train_samples, 2 * s.validation_samples);
  opt.steps = s.steps;
  opt.patience = 1000000;
  StatusOr<std::vector<CriticTestResult>> ended = RunCriticTest(sim, opt, PpoConfig{});
  ASSERT_TRUE(ended.ok());
  EXPECT_EQ((*ended)[0].steps_run, s.steps);
  EXPECT_EQ((*ended)[0].explained_variance, s.explained_variance);
  EXPECT_EQ((*ended)[0].final_train_loss, s.final_train_loss);
  EXPECT_EQ((*ended)[0].validation_explained_variance, s.validation_explained_variance);
  opt.validation = 0.5;
  opt.patience = 0;
  EXPECT_EQ(RunCriticTest(sim, opt, PpoConfig{}).status().message(),
            "critic test: check_every and patience must be at least 1");
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Methods, ResumeTest, ::testing::Values("tag-mappo", "mlp-mappo", "qmix"),
                         [](const auto& info) {
                           std::string n = info.param;
                           n.erase(std::remove(n.begin(), n.end(), '-'), n.end());
                           return n;
                         });

}  // namespace
}  // namespace tag::learn

namespace tag::learn {
namespace {

TEST(FlatAdamTest, MatchesTorchAdamWithClipping) {
  torch::manual_seed(9);
  TagCriticOptions o;
  o.ego_dim = 12;
  auto a = std::make_shared<TagCriticImpl>(o);
  auto b = std::make_shared<TagCriticImpl>(o);
  {
    torch::NoGradGuard g;
    auto pa = a->parameters(), pb = b->parameters();
    for (size_t i = 0; i < pa.size(); ++i) pb[i].copy_(pa[i]);
  }
  torch::optim::Adam ref(a->parameters(), torch::optim::AdamOptions(1e-2));
  FlatAdam flat(b->parameters(), 1e-2);
  CriticInput in;
  in.ego = torch::randn({32, 12});
  in.neighbours = torch::randn({32, 4, 10});
  in.mask = torch::ones({32, 4});
  const torch::Tensor y = torch::randn({32}) * 10;
  for (int step = 0; step < 20; ++step) {
    ref.zero_grad();
    (a->Forward(in, torch::Tensor()) - y).pow(2).mean().backward();
    torch::nn::utils::clip_grad_norm_(a->parameters(), 1.0);
    ref.step();
    flat.ZeroGrad();
    (b->Forward(in, torch::Tensor()) - y).pow(2).mean().backward();
    flat.ClipGradNorm(1.0);
    flat.Step();
  }
  auto pa = a->parameters(), pb = b->parameters();
  for (size_t i = 0; i < pa.size(); ++i)
    EXPECT_TRUE(torch::allclose(pa[i], pb[i], 1e-5, 1e-6))
        << i << ": max |diff| " << (pa[i] - pb[i]).abs().max().item<double>() << " of max |p| "
        << pa[i].abs().max().item<double>();
}

}  // namespace
}  // namespace tag::learn
