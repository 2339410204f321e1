// Simulator throughput.  Run: build/tests/envsim_benchmark
//   BM_Step/4/140        one slot at the paper's size (K_U = 4, M = 140)
//   BM_StepScale/K/M     the scale sweep: K_U in {4, 16, 64}, M in {140, 1000, 10000}
//   BM_VectorStep/E      a batch of E environments (time is per environment-slot;
//                        E = 8: the yardstick of tagenv's batched env, deploy/bench/bench_tagenv.py)
//   BM_BatchedStep/8     tagenv's BatchedEnv in C++ (VectorStep + states, metrics, resets)
//   BM_Evaluate/4/140    channel + association + metrics only (no mobility, no obs)
#include <benchmark/benchmark.h>

#include "services/envsim/env/vector_env.h"
#include "services/envsim/python/batched_env.h"

namespace tag::envsim {
namespace {

SimConfig Sized(int uavs, int users) {
  SimConfig cfg = *ScenarioPreset("urban");
  cfg.uav.count = uavs;
  cfg.users.count = users;
  cfg.episode.slots = 1 << 30;  // never done inside a benchmark
  return cfg;
}

void StepLoop(benchmark::State& state, UavNetworkEnv& env, bool with_obs) {
  std::vector<int> actions(env.spec().num_agents);
  std::vector<float> obs(env.spec().num_agents * env.spec().obs_dim);
  int t = 0;
  for (auto _ : state) {
    for (size_t k = 0; k < actions.size(); ++k) actions[k] = (t + int(k)) % kNumActions;
    benchmark::DoNotOptimize(env.Step(actions));
    if (with_obs) env.Observations(obs.data());
    benchmark::ClobberMemory();
    ++t;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["links"] = (env.spec().num_agents + 1.0) * env.spec().num_users;
}

// Step + every agent's observation: what a training slot costs.
void BM_Step(benchmark::State& state) {
  UavNetworkEnv env(Sized(state.range(0), state.range(1)));
  env.Reset(1);
  StepLoop(state, env, true);
}
BENCHMARK(BM_Step)->Args({4, 140});

void BM_StepNoObs(benchmark::State& state) {
  UavNetworkEnv env(Sized(state.range(0), state.range(1)));
  env.Reset(1);
  StepLoop(state, env, false);
}
BENCHMARK(BM_StepNoObs)->Args({4, 140});

void BM_StepScale(benchmark::State& state) {
  UavNetworkEnv env(Sized(state.range(0), state.range(1)));
  env.Reset(1);
  StepLoop(state, env, true);
  state.counters["ns_per_link"] = benchmark::Counter(
      state.counters["links"], benchmark::Counter::kIsIterationInvariantRate |
                                   benchmark::Counter::kInvert);
}
BENCHMARK(BM_StepScale)
    ->ArgsProduct({{4, 16, 64}, {140, 1000, 10000}})
    ->Unit(benchmark::kMicrosecond);

void BM_VectorStep(benchmark::State& state) {
  const int e = state.range(0);
  VectorEnv venv(Sized(4, 140), e, 1);
  venv.Reset(0, MobilityPhase::kStandard);
  std::vector<int> actions(e * 4);
  std::vector<float> obs(e * 4 * venv.spec().obs_dim);
  std::vector<StepResult> results;
  int t = 0;
  for (auto _ : state) {
    for (size_t i = 0; i < actions.size(); ++i) actions[i] = (t + int(i)) % kNumActions;
    venv.Step(actions, results);
    venv.Observations(obs.data());
    benchmark::ClobberMemory();
    ++t;
  }
  state.SetItemsProcessed(state.iterations() * e);  // environment-slots
}
BENCHMARK(BM_VectorStep)->Arg(1)->Arg(8)->Arg(16)->Arg(64);

// tagenv's batch without Python: VectorStep's work plus global states,
// per-env metrics and a reset every T slots (the paper's 200).
void BM_BatchedStep(benchmark::State& state) {
  const int e = state.range(0);
  SimConfig cfg = Sized(4, 140);
  cfg.episode.slots = 200;
  BatchedEnv batch(cfg, e, 1, 1, std::nullopt);
  std::vector<int32_t> actions(e * 4);
  std::string error;
  int t = 0;
  for (auto _ : state) {
    for (size_t i = 0; i < actions.size(); ++i) actions[i] = (t + int(i)) % kNumActions;
    benchmark::DoNotOptimize(batch.Step(actions.data(), &error));
    benchmark::ClobberMemory();
    ++t;
  }
  state.SetItemsProcessed(state.iterations() * e);  // environment-slots
}
BENCHMARK(BM_BatchedStep)->Arg(8);

void BM_Evaluate(benchmark::State& state) {
  const SimConfig cfg = Sized(state.range(0), state.range(1));
  UavNetworkEnv env(cfg);
  env.Reset(1);
  ChannelModel channel(ChannelParamsOf(cfg));
  SlotEvaluator evaluator(SlotEvaluatorParamsOf(cfg));
  NodePositions nodes;
  const int k = cfg.uav.count + 1;
  nodes.x_m.resize(k);
  nodes.y_m.resize(k);
  nodes.z_m.resize(k);
  nodes.x_m[0] = 500;
  nodes.y_m[0] = 500;
  nodes.z_m[0] = 25;
  for (int i = 1; i < k; ++i) {
    nodes.x_m[i] = env.uavs()[i - 1].pos_m.x();
    nodes.y_m[i] = env.uavs()[i - 1].pos_m.y();
    nodes.z_m[i] = env.uavs()[i - 1].pos_m.z();
  }
  const Eigen::ArrayXd shadow = Eigen::ArrayXd::Ones(cfg.users.count);
  std::vector<bool> active(k, true);
  std::vector<double> speeds(k - 1, 5.0);
  std::vector<int> prev;
  Eigen::ArrayXXd rx;
  SlotDetail d;
  for (auto _ : state) {
    channel.ReceivedPowerMw(nodes, env.users(), shadow, rx);
    benchmark::DoNotOptimize(evaluator.Evaluate(rx, active, speeds, prev, d));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Evaluate)->Args({4, 140});

}  // namespace
}  // namespace tag::envsim

BENCHMARK_MAIN();
