// The actor's per-slot inference cost.  Run: build/tests/policy_benchmark
//   BM_PolicyPerObservation/E   E observations, one matrix-vector chain each
//   BM_PolicyBatch/E            the same E observations as one batch (LogProbsBatch)
// items_per_second = observations per second; an actor answers E = 16 per slot.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "common/policy.h"

namespace tag {
namespace {

constexpr int kObs = 40, kActions = 11;

ActorPolicy RandomPolicy() {
  const PolicyArch arch = PolicyArch::Mlp(kObs, kActions);
  PolicyWeights w;
  w.arch = arch;
  std::srand(1);
  for (size_t l = 0; l + 1 < arch.dims.size(); ++l) {
    w.weight.push_back(Eigen::MatrixXf::Random(arch.dims[l + 1], arch.dims[l]) * 0.3f);
    w.bias.push_back(Eigen::VectorXf::Random(arch.dims[l + 1]) * 0.1f);
  }
  return ActorPolicy(w);
}

std::vector<float> RandomObservations(int n) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<float> obs(static_cast<size_t>(n) * kObs);
  for (float& x : obs) x = u(rng);
  return obs;
}

void BM_PolicyPerObservation(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const ActorPolicy policy = RandomPolicy();
  const std::vector<float> obs = RandomObservations(n);
  std::mt19937_64 rng(3);
  for (auto _ : state) {
    for (int e = 0; e < n; ++e) {
      float lp;
      benchmark::DoNotOptimize(policy.Sample(&obs[static_cast<size_t>(e) * kObs], rng, &lp));
    }
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_PolicyPerObservation)->Arg(1)->Arg(16)->Unit(benchmark::kMicrosecond);

void BM_PolicyBatch(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const ActorPolicy policy = RandomPolicy();
  const std::vector<float> obs = RandomObservations(n);
  std::vector<float> lp(static_cast<size_t>(n) * kActions);
  std::mt19937_64 rng(3);
  for (auto _ : state) {
    policy.LogProbsBatch(obs.data(), n, lp.data());
    for (int e = 0; e < n; ++e)
      benchmark::DoNotOptimize(policy.SampleFrom(&lp[static_cast<size_t>(e) * kActions], rng));
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_PolicyBatch)->Arg(1)->Arg(16)->Arg(64)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace tag

BENCHMARK_MAIN();
