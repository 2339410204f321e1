// The hand-written passes (nets/eigen_backprop.h) against LibTorch autograd
// on the same modules and minibatch: every parameter's gradient and the loss
// statistics agree to float rounding.  The inputs cover both sides of the PPO
// clip, both branches of the Huber loss, masked slots and a row with every
// slot masked (a failed ego), with and without the ego skip.
#include <gtest/gtest.h>

#include <random>

#include "services/learner/mappo/mappo.h"
#include "services/learner/nets/networks.h"

namespace tag::learn {
namespace {

torch::Tensor Random(std::initializer_list<int64_t> shape, float scale = 1.0f) {
  return torch::randn(shape) * scale;
}

// Fresh zero gradients on every parameter (FlatAdam would give views).
void ZeroGrads(torch::nn::Module& m) {
  for (auto& p : m.parameters()) p.mutable_grad() = torch::zeros_like(p);
}

std::vector<torch::Tensor> Grads(torch::nn::Module& m) {
  std::vector<torch::Tensor> g;
  for (auto& p : m.parameters()) g.push_back(p.grad().clone());
  return g;
}

void ExpectSameGrads(const std::vector<torch::Tensor>& want, const std::vector<torch::Tensor>& got,
                     const std::vector<std::string>& names) {
  ASSERT_EQ(want.size(), got.size());
  for (size_t i = 0; i < want.size(); ++i) {
    // Float rounding of other summation orders: well under 1e-4 of the
    // tensor's largest gradient (a wrong term is off by percents).
    const double scale = want[i].abs().max().item<double>();
    const double diff = (want[i] - got[i]).abs().max().item<double>();
    EXPECT_LT(diff, 1e-4 * scale + 1e-9) << names[i] << ": max |autograd - eigen| " << diff
                                         << ", max |grad| " << scale;
    EXPECT_GT(got[i].abs().max().item<double>(), 0.0) << names[i] << " got no gradient";
  }
}

std::vector<std::string> Names(torch::nn::Module& m) {
  std::vector<std::string> n;
  for (const auto& p : m.named_parameters()) n.push_back(p.key());
  return n;
}

// Autograd's PPO pass on `actor`, with old log-probs off by up to +-0.5 from
// the actor's own (ratios inside and outside the clip range): the gradients
// and statistics the hand-written passes must give, and the old log-probs.
struct AutogradPpo {
  torch::Tensor old_lp;
  std::vector<torch::Tensor> grads;
  double policy_loss = 0, entropy = 0, approx_kl = 0, outside_clip = 0;
};
AutogradPpo AutogradPpoPass(ActorNet& actor, const torch::Tensor& obs, const torch::Tensor& actions,
                            const torch::Tensor& adv, double clip, double entropy_coef) {
  AutogradPpo r;
  torch::Tensor lp_now;
  {
    torch::NoGradGuard no_grad;
    lp_now = actor->LogProbs(obs).gather(1, actions.unsqueeze(1)).squeeze(1);
  }
  r.old_lp = (lp_now + (torch::rand({obs.size(0)}) - 0.5)).contiguous();
  r.outside_clip =
      ((torch::exp(lp_now - r.old_lp) - 1).abs() > clip).to(torch::kFloat64).mean().item<double>();
  EXPECT_GT(r.outside_clip, 0.2);  // both sides of the clip are tested
  EXPECT_LT(r.outside_clip, 0.8);
  ZeroGrads(*actor);
  const torch::Tensor lp_all = actor->LogProbs(obs);
  const torch::Tensor new_lp = lp_all.gather(1, actions.unsqueeze(1)).squeeze(1);
  const torch::Tensor policy_loss = PpoClipLoss(new_lp, r.old_lp, adv, clip);
  const torch::Tensor entropy = -(torch::exp(lp_all) * lp_all).sum(-1).mean();
  (policy_loss - entropy_coef * entropy).backward();
  r.grads = Grads(*actor);
  r.policy_loss = policy_loss.item<double>();
  r.entropy = entropy.item<double>();
  r.approx_kl = (r.old_lp - new_lp).mean().item<double>();
  ZeroGrads(*actor);
  return r;
}

void ExpectSameStats(const AutogradPpo& want, const ActorLossStats& got) {
  EXPECT_NEAR(got.policy_loss, want.policy_loss, 1e-5);
  EXPECT_NEAR(got.entropy, want.entropy, 1e-5);
  EXPECT_NEAR(got.approx_kl, want.approx_kl, 1e-5);
  EXPECT_NEAR(got.clip_fraction, want.outside_clip, 1e-9);
}

TEST(EigenBackpropTest, MlpActorPpoLossMatchesAutograd) {
  torch::manual_seed(7);
  const int B = 37, A = 11;
  StatusOr<PolicyArch> arch = PolicyArch::OfKind("mlp", 40, A, 64);
  ASSERT_TRUE(arch.ok());
  ActorNet actor(*arch);
  {  // a last layer of ordinary size, so the policy is far from uniform
    torch::NoGradGuard no_grad;
    for (auto& p : actor->parameters()) p.normal_(0, 0.3);
  }
  const torch::Tensor obs = Random({B, 40});
  const torch::Tensor actions = torch::randint(0, A, {B}, torch::kInt64);
  const torch::Tensor adv = Random({B}).contiguous();
  const double clip = 0.2, entropy_coef = 0.05;
  const AutogradPpo want = AutogradPpoPass(actor, obs, actions, adv, clip, entropy_coef);

  BackpropWorkspace ws;
  const ActorLossStats st = MlpActorPpoBackward(
      actor->DenseLayers(), obs.contiguous().data_ptr<float>(), B, actions.data_ptr<int64_t>(),
      want.old_lp.data_ptr<float>(), adv.data_ptr<float>(), clip, entropy_coef, &ws);
  ExpectSameGrads(want.grads, Grads(*actor), Names(*actor));
  ExpectSameStats(want, st);
}

// The attention actor: 5 neighbour slots (obs_dim 19 + 7 x 5), one row with
// no neighbour present (it pools nothing), one with all present.  W_k's bias
// is the one parameter without a gradient (the softmax cancels it): autograd's
// is rounding, the hand-written one exactly 0.
TEST(EigenBackpropTest, AttentionActorPpoLossMatchesAutograd) {
  torch::manual_seed(9);
  const int B = 31, A = 11, S = 5, od = PolicyArch::kNonNeighbourSize + PolicyArch::kNeighbourSize * S;
  StatusOr<PolicyArch> arch = PolicyArch::OfKind("attention", od, A, 64);
  ASSERT_TRUE(arch.ok());
  ASSERT_EQ(arch->neighbour_slots(), S);
  ActorNet actor(*arch);
  {
    torch::NoGradGuard no_grad;
    for (auto& p : actor->parameters()) p.normal_(0, 0.3);
  }
  torch::Tensor obs = Random({B, od});
  {  // the present flags: 0 or 1, row 2 none, row 3 all
    const torch::Tensor flags = (torch::rand({B, S}) > 0.4).to(torch::kFloat32);
    flags[2].zero_();
    flags[3].fill_(1.0f);
    for (int s = 0; s < S; ++s)
      obs.select(1, PolicyArch::kNeighbourOffset + PolicyArch::kNeighbourSize * s +
                        PolicyArch::kNeighbourFeatures)
          .copy_(flags.select(1, s));
  }
  obs = obs.contiguous();
  const torch::Tensor actions = torch::randint(0, A, {B}, torch::kInt64);
  const torch::Tensor adv = Random({B}).contiguous();
  const double clip = 0.2, entropy_coef = 0.05;
  const AutogradPpo autograd = AutogradPpoPass(actor, obs, actions, adv, clip, entropy_coef);

  BackpropWorkspace ws;
  const ActorLossStats st = AttentionActorPpoBackward(
      actor->DenseLayers(), S, obs.data_ptr<float>(), B, actions.data_ptr<int64_t>(),
      autograd.old_lp.data_ptr<float>(), adv.data_ptr<float>(), clip, entropy_coef, &ws);
  std::vector<torch::Tensor> want = autograd.grads;
  std::vector<torch::Tensor> got = Grads(*actor);
  std::vector<std::string> names = Names(*actor);
  const size_t key_bias = 7;  // fc3.bias, after the weights and biases of fc0..fc2 and fc3.weight
  ASSERT_EQ(names[key_bias], "fc3.bias");
  EXPECT_EQ(got[key_bias].abs().max().item<double>(), 0.0);
  EXPECT_LT(want[key_bias].abs().max().item<double>(),
            1e-5 * want[key_bias - 1].abs().max().item<double>());
  for (auto* v : {&want, &got}) v->erase(v->begin() + key_bias);
  names.erase(names.begin() + key_bias);
  ExpectSameGrads(want, got, names);
  ExpectSameStats(autograd, st);
}

void CheckTagCritic(bool ego_skip) {
  torch::manual_seed(ego_skip ? 11 : 12);
  const int B = 29, S = 4, ego_dim = 23, nd = 11;
  TagCriticOptions o;
  o.ego_dim = ego_dim;
  o.neighbour_dim = nd;
  o.hidden = 64;
  o.attn_dim = 32;
  o.ego_skip = ego_skip;
  TagCriticImpl critic(o);
  CriticInput in;
  in.ego = Random({B, ego_dim});
  in.neighbours = Random({B, S, nd});
  in.mask = (torch::rand({B, S}) > 0.3).to(torch::kFloat32);
  in.mask[3].zero_();  // a failed ego: every slot masked
  in.mask[4].fill_(1.0f);
  // Targets far enough that some residuals pass the Huber delta of 0.5.
  const torch::Tensor target = Random({B}, 1.0f);
  const double delta = 0.5;

  ZeroGrads(critic);
  const torch::Tensor v = critic.Forward(in, torch::Tensor());
  const torch::Tensor loss = ValueLoss(v, target, delta);
  loss.backward();
  const double beyond = ((v.detach() - target).abs() > delta).to(torch::kFloat64).mean().item<double>();
  ASSERT_GT(beyond, 0.1);
  ASSERT_LT(beyond, 0.9);
  const std::vector<torch::Tensor> want = Grads(critic);
  const torch::Tensor alpha = critic.last_attention();

  ZeroGrads(critic);
  BackpropWorkspace ws;
  const CriticLossStats st = TagCriticHuberBackward(
      critic.Params(), in.ego.data_ptr<float>(), in.neighbours.data_ptr<float>(),
      in.mask.data_ptr<float>(), B, S, target.data_ptr<float>(), delta, &ws);
  ExpectSameGrads(want, Grads(critic), Names(critic));
  EXPECT_NEAR(st.value_loss, loss.item<double>(), 1e-5);
  EXPECT_NEAR(st.attention_entropy,
              -(alpha * torch::log(alpha.clamp_min(1e-12))).sum(-1).mean().item<double>(), 1e-5);
  EXPECT_NEAR(st.present_neighbours, (in.mask > 0.5).sum(-1).to(torch::kFloat64).mean().item<double>(),
              1e-9);
}

TEST(EigenBackpropTest, TagCriticHuberLossMatchesAutograd) { CheckTagCritic(true); }
TEST(EigenBackpropTest, TagCriticWithoutEgoSkipMatchesAutograd) { CheckTagCritic(false); }

TEST(EigenBackpropTest, MlpCriticHuberLossMatchesAutograd) {
  torch::manual_seed(13);
  const int B = 31, flat = 57;
  MlpCriticImpl critic(flat, 64);
  CriticInput in;
  in.flat = Random({B, flat});
  const torch::Tensor target = Random({B}, 1.0f);
  ZeroGrads(critic);
  const torch::Tensor loss = ValueLoss(critic.Forward(in, torch::Tensor()), target, 0.5);
  loss.backward();
  const std::vector<torch::Tensor> want = Grads(critic);
  ZeroGrads(critic);
  BackpropWorkspace ws;
  const CriticLossStats st = MlpCriticHuberBackward(critic.DenseLayers(), in.flat.data_ptr<float>(),
                                                    B, target.data_ptr<float>(), 0.5, &ws);
  ExpectSameGrads(want, Grads(critic), Names(critic));
  EXPECT_NEAR(st.value_loss, loss.item<double>(), 1e-5);
}

}  // namespace
}  // namespace tag::learn

namespace tag::learn {
namespace {

// A random rollout of T slots, E environments, K agents for either critic.
Rollout RandomRollout(CriticArch critic, int T, int E, int K, uint64_t seed) {
  Rollout r;
  r.obs_dim = 40;
  if (critic == CriticArch::kTag) {
    r.ego_dim = 57;
    r.slots = 4;
    r.neighbour_dim = 11;
  } else {
    r.flat_dim = 77;
  }
  r.Resize(T, E, K);
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> n(0, 1);
  for (auto* v : {&r.obs, &r.ego, &r.neighbours, &r.flat, &r.rewards})
    for (auto& x : *v) x = n(rng);
  for (auto& x : r.mask) x = (rng() % 4) ? 1.0f : 0.0f;
  for (auto& x : r.alive) x = 1;
  for (auto& x : r.acted) x = 1;
  for (auto& x : r.log_probs) x = -2.4f;
  for (auto& a : r.actions) a = static_cast<int64_t>(rng() % 11);
  return r;
}

std::vector<torch::Tensor> Params(MappoLearner& m) {
  std::vector<torch::Tensor> p;
  for (const auto& t : m.actor()->parameters()) p.push_back(t.detach().clone());
  for (const auto& t : m.critic()->parameters()) p.push_back(t.detach().clone());
  return p;
}

// update_threads only changes who computes: the actor's and the critic's
// passes share nothing, so one thread and two give the same weights, bit for
// bit, after several updates.
TEST(EigenBackpropTest, TwoUpdateThreadsGiveTheSameWeightsAsOne) {
  for (const auto& [critic, actor] : std::vector<std::pair<CriticArch, ActorArch>>{
           {CriticArch::kTag, ActorArch::kMlp},
           {CriticArch::kMlp, ActorArch::kMlp},
           {CriticArch::kTag, ActorArch::kAttention}}) {
    std::vector<std::vector<torch::Tensor>> after;
    for (int threads : {1, 2}) {
      PpoConfig cfg;
      cfg.critic = critic;
      cfg.actor = actor;
      cfg.epochs = 3;
      cfg.minibatch = 64;
      cfg.update_threads = threads;
      MappoLearner m(cfg, 40, 11, 57, 4, 11, 77, 5);
      for (int u = 0; u < 3; ++u) m.Update(RandomRollout(critic, 20, 2, 4, 10 + u), 0.1 * u);
      after.push_back(Params(m));
    }
    ASSERT_EQ(after[0].size(), after[1].size());
    for (size_t i = 0; i < after[0].size(); ++i)
      EXPECT_TRUE(torch::equal(after[0][i], after[1][i]))
          << Name(critic) << " critic, " << Name(actor) << " actor, parameter " << i;
  }
}

// The update in two halves (the learner node starts the next rollout in
// between): BeginUpdate leaves the same policy as Update, FinishUpdate the
// same critic and statistics, bit for bit, update after update.  With one
// thread the critic is untouched until FinishUpdate (its epochs run there).
TEST(EigenBackpropTest, BeginUpdateGivesThePolicyAndFinishUpdateTheCritic) {
  for (const auto& [critic, threads] :
       std::vector<std::pair<CriticArch, int>>{
           {CriticArch::kTag, 1}, {CriticArch::kTag, 2}, {CriticArch::kMlp, 2}}) {
    PpoConfig cfg;
    cfg.critic = critic;
    cfg.epochs = 3;
    cfg.minibatch = 64;
    cfg.ros_actor = true;
    cfg.update_threads = threads;
    MappoLearner whole(cfg, 40, 11, 57, 4, 11, 77, 5), halves(cfg, 40, 11, 57, 4, 11, 77, 5);
    const size_t actor_params = whole.actor()->parameters().size();
    for (int u = 0; u < 3; ++u) {
      const std::string where = Name(critic) + " critic, " + std::to_string(threads) +
                                " thread(s), update " + std::to_string(u);
      const Rollout r = RandomRollout(critic, 20, 2, 4, 10 + u);
      const UpdateStats want = whole.Update(r, 0.1 * u);
      const std::vector<torch::Tensor> critic_before = Params(halves);
      UpdateStats got = halves.BeginUpdate(r, 0.1 * u);
      const std::vector<torch::Tensor> mid = Params(halves), end_want = Params(whole);
      for (size_t i = 0; i < actor_params; ++i)
        EXPECT_TRUE(torch::equal(mid[i], end_want[i])) << where << ", actor parameter " << i;
      EXPECT_EQ(halves.policy_version(), whole.policy_version()) << where;
      EXPECT_EQ(got.policy_loss, want.policy_loss) << where;
      EXPECT_EQ(got.value_loss, 0.0) << where << ": the critic's numbers come with FinishUpdate";
      if (threads == 1) {
        for (size_t i = actor_params; i < mid.size(); ++i)
          EXPECT_TRUE(torch::equal(mid[i], critic_before[i]))
              << where << ", critic parameter " << i;
      }
      halves.FinishUpdate(&got);
      const std::vector<torch::Tensor> end = Params(halves);
      for (size_t i = actor_params; i < end.size(); ++i) {
        EXPECT_TRUE(torch::equal(end[i], end_want[i])) << where << ", critic parameter " << i;
        EXPECT_FALSE(torch::equal(end[i], critic_before[i])) << where << ", critic parameter " << i;
      }
      EXPECT_EQ(got.value_loss, want.value_loss) << where;
      EXPECT_NE(got.value_loss, 0.0) << where;
      auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
      EXPECT_TRUE(same(got.attention_entropy, want.attention_entropy)) << where;  // NaN: MLP critic
      EXPECT_TRUE(same(got.present_neighbours, want.present_neighbours)) << where;
      EXPECT_EQ(std::isnan(got.attention_entropy), critic == CriticArch::kMlp) << where;
    }
  }
}

// Both engines take the random draws of an update (the epochs' shuffles,
// the actor's and the critic's ROS) from MappoLearner::DrawUpdate, the eigen
// engine in two loops, the libtorch engine in one: each minibatch must get
// its own draws, so the two end an update with the same weights up to
// rounding.  The control: libtorch without the actor's ROS (fewer draws,
// the rest shifted) ends far away.
TEST(EigenBackpropTest, TheEnginesMakeTheSameDraws) {
  Rollout r = RandomRollout(CriticArch::kTag, 20, 2, 4, 10);
  for (size_t i = 0; i < r.obs.size(); i += r.obs_dim)  // 3 neighbours present: ROS has work
    for (int j = 0; j < 3; ++j)
      r.obs[i + PolicyArch::kNeighbourOffset + j * PolicyArch::kNeighbourSize +
            PolicyArch::kNeighbourFeatures] = 1.0f;
  auto after = [&](UpdateEngine engine, bool ros_actor) {
    PpoConfig cfg;
    cfg.engine = engine;
    cfg.epochs = 2;
    cfg.minibatch = 64;
    cfg.ros_actor = ros_actor;
    MappoLearner m(cfg, 40, 11, 57, 4, 11, 77, 5);
    m.Update(r, 0.0);
    return Params(m);
  };
  auto max_diff = [](const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
    double d = 0;
    for (size_t i = 0; i < a.size(); ++i) d = std::max(d, (a[i] - b[i]).abs().max().item<double>());
    return d;
  };
  const std::vector<torch::Tensor> eigen = after(UpdateEngine::kEigen, true);
  const double same = max_diff(eigen, after(UpdateEngine::kLibTorch, true));
  const double other = max_diff(eigen, after(UpdateEngine::kLibTorch, false));
  EXPECT_LT(same, 1e-5);
  EXPECT_GT(other, 1e-4);
}

// The eigen engine trains the attention actor too: there W_k's bias gets no
// gradient (the softmax cancels it), so it stays as initialised; under
// LibTorch autograd its rounding-level gradient, scaled up by Adam, moves it
// (the control that shows the check can see a move).
TEST(EigenBackpropTest, TheEigenEngineTrainsTheAttentionActor) {
  for (const UpdateEngine engine : {UpdateEngine::kEigen, UpdateEngine::kLibTorch}) {
    PpoConfig cfg;
    cfg.actor = ActorArch::kAttention;
    cfg.engine = engine;
    cfg.epochs = 2;
    cfg.minibatch = 64;
    MappoLearner m(cfg, 40, 11, 57, 4, 11, 77, 5);
    const std::vector<torch::Tensor> before = Params(m);
    m.Update(RandomRollout(CriticArch::kTag, 20, 2, 4, 10), 0.0);
    const std::vector<torch::Tensor> after = Params(m);
    const size_t w_k_bias = 7;  // fc0..fc2's weights and biases, then fc3.weight
    ASSERT_EQ(after[w_k_bias].sizes(), before[w_k_bias].sizes());
    EXPECT_EQ(torch::equal(after[w_k_bias], before[w_k_bias]), engine == UpdateEngine::kEigen)
        << Name(engine);
    EXPECT_FALSE(torch::equal(after[w_k_bias - 1], before[w_k_bias - 1])) << Name(engine) << ": W_k";
  }
}

}  // namespace
}  // namespace tag::learn
