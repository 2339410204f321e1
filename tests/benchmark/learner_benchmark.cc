// The learning core's costs.  Run: build/tests/learner_benchmark
//   BM_ActorStep/256       actor forward + backward + Adam on one minibatch
//   BM_TagCriticStep/256   TA-GAT critic forward (with ROS) + Huber + backward + Adam
//   BM_MlpCriticStep/256   MLP-MAPPO critic, same
//   BM_PpoUpdate/E/critic/width/engine  one whole MAPPO update on E episodes (10 epochs,
//                          minibatch 256), engine 2 eigen on two threads (the default),
//                          1 eigen on one, 0 libtorch;
//                          items_per_second = episodes per second
//   BM_PpoUpdateAttention/E/critic/width/engine  the same with the attention actor
//   BM_QmixTrain/B         one QMIX gradient step at batch B (sample from a full replay,
//                          double-Q target, mixer, backward, Adam, Polyak targets)
#include <benchmark/benchmark.h>

#include "services/envsim/env/network_env.h"
#include "services/learner/mappo/mappo.h"
#include "services/learner/qmix/qmix.h"

namespace tag::learn {
namespace {

constexpr int kObs = 40, kState = 133, kEgo = kObs + kState + 4, kSlots = 4,
              kNd = rollout::CriticGraphLayout::kNeighbourDim, kFlat = 4 * kObs + kState + 4;

void BM_ActorStep(benchmark::State& state) {
  UseOneThread();
  ActorNet net(PolicyArch::Mlp(kObs, 11));
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-4));
  const int b = state.range(0);
  const torch::Tensor obs = torch::randn({b, kObs});
  const torch::Tensor act = torch::randint(0, 11, {b}, torch::kInt64);
  const torch::Tensor adv = torch::randn({b});
  const torch::Tensor old_lp = torch::full({b}, -2.4f);
  for (auto _ : state) {
    const torch::Tensor lp = net->LogProbs(obs);
    const torch::Tensor loss = PpoClipLoss(lp.gather(1, act.unsqueeze(1)).squeeze(1), old_lp,
                                           adv, 0.2) -
                               0.1 * (-(torch::exp(lp) * lp).sum(-1).mean());
    opt.zero_grad();
    loss.backward();
    opt.step();
  }
}
BENCHMARK(BM_ActorStep)->Arg(256)->Unit(benchmark::kMicrosecond);

void CriticStep(benchmark::State& state, const std::string& kind) {
  UseOneThread();
  const int b = state.range(0);
  std::shared_ptr<CriticImpl> critic;
  CriticInput in;
  torch::Tensor perm;
  if (kind == "tag") {
    TagCriticOptions o;
    o.ego_dim = kEgo;
    o.neighbour_dim = kNd;
    o.hidden = state.range(1);
    o.attn_dim = std::max<int>(8, o.hidden / 2);
    critic = std::make_shared<TagCriticImpl>(o);
    in.ego = torch::randn({b, kEgo});
    in.neighbours = torch::randn({b, kSlots, kNd});
    in.mask = torch::ones({b, kSlots});
    perm = std::get<1>(torch::sort(torch::rand({b, kSlots}), 1));
  } else {
    critic = std::make_shared<MlpCriticImpl>(kFlat, 128);
    in.flat = torch::randn({b, kFlat});
  }
  torch::optim::Adam opt(critic->parameters(), torch::optim::AdamOptions(5e-4));
  const torch::Tensor target = torch::randn({b});
  for (auto _ : state) {
    const torch::Tensor loss = torch::nn::functional::huber_loss(
        critic->Forward(in, perm), target,
        torch::nn::functional::HuberLossFuncOptions().delta(2.0));
    opt.zero_grad();
    loss.backward();
    opt.step();
  }
}
void BM_TagCriticStep(benchmark::State& s) { CriticStep(s, "tag"); }
void BM_MlpCriticStep(benchmark::State& s) { CriticStep(s, "mlp"); }
BENCHMARK(BM_TagCriticStep)->Args({256, 64})->Args({256, 32})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MlpCriticStep)->Args({256, 0})->Unit(benchmark::kMicrosecond);

void PpoUpdate(benchmark::State& state, ActorArch actor) {
  UseOneThread();
  const int e = state.range(0);
  const CriticArch kind = state.range(1) ? CriticArch::kTag : CriticArch::kMlp;
  PpoConfig cfg;
  cfg.actor = actor;
  cfg.critic = kind;
  cfg.critic_hidden = state.range(2);
  cfg.engine = state.range(3) ? UpdateEngine::kEigen : UpdateEngine::kLibTorch;
  cfg.update_threads = state.range(3) == 2 ? 2 : 1;
  MappoLearner learner(cfg, kObs, 11, kEgo, kSlots, kNd, kFlat, 1);
  Rollout r;
  r.obs_dim = kObs;
  if (kind == CriticArch::kTag) {
    r.ego_dim = kEgo;
    r.slots = kSlots;
    r.neighbour_dim = kNd;
  } else {
    r.flat_dim = kFlat;
  }
  r.Resize(200, e, 4);
  std::mt19937_64 rng(1);
  std::normal_distribution<float> n(0, 1);
  for (auto& x : r.obs) x = n(rng);
  for (auto& x : r.ego) x = n(rng);
  for (auto& x : r.neighbours) x = n(rng);
  for (auto& x : r.mask) x = 1.0f;
  for (auto& x : r.flat) x = n(rng);
  for (auto& x : r.rewards) x = n(rng);
  for (auto& x : r.alive) x = 1;
  for (auto& x : r.acted) x = 1;
  for (auto& x : r.log_probs) x = -2.4f;
  for (auto& a : r.actions) a = rng() % 11;
  for (auto _ : state) benchmark::DoNotOptimize(learner.Update(r, 0.0));
  state.SetItemsProcessed(state.iterations() * e);  // items/s = episodes updated per second
}
void BM_PpoUpdate(benchmark::State& state) { PpoUpdate(state, ActorArch::kMlp); }
void BM_PpoUpdateAttention(benchmark::State& state) { PpoUpdate(state, ActorArch::kAttention); }
// Args: E, critic (1 tag, 0 mlp), critic_hidden, engine (2 eigen on two threads,
// 1 eigen, 0 libtorch).
BENCHMARK(BM_PpoUpdateAttention)
    ->Args({8, 1, 64, 1})
    ->Args({8, 1, 64, 0})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PpoUpdate)
    ->Args({8, 1, 64, 2})
    ->Args({8, 1, 64, 1})
    ->Args({8, 1, 64, 0})
    ->Args({8, 0, 64, 2})
    ->Args({8, 0, 64, 1})
    ->Args({8, 0, 64, 0})
    ->Args({8, 1, 32, 1})
    ->Args({8, 0, 32, 1})
    ->Unit(benchmark::kMillisecond);

void BM_QmixTrain(benchmark::State& state) {
  UseOneThread();
  QmixConfig cfg;
  cfg.batch_size = static_cast<int>(state.range(0));
  cfg.warmup_episodes = 1;
  const int T = 200, E = 8, K = 4, state_dim = 133;
  QmixLearner learner(cfg, K, kObs, 11, state_dim, T, 1);
  rollout::StepRecord rec;
  rollout::SizeStepRecord(rec, E, K, kObs, state_dim);
  rec.obs.assign(rec.obs.size(), 0.1f);
  rec.global_state.assign(rec.global_state.size(), 0.2f);
  rec.rewards.assign(E, 1.0f);
  for (int round = 0; round < cfg.replay_episodes / E; ++round) {
    learner.replay().BeginEpisodes(E);
    for (int t = 0; t <= T; ++t) learner.replay().AddRow(t, 0, rec);
  }
  for (auto _ : state) benchmark::DoNotOptimize(learner.Train(1));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_QmixTrain)->Arg(256)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace tag::learn

BENCHMARK_MAIN();
