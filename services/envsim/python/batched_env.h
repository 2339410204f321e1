// BatchedEnv: N environments stepped in C++ for the Python vector env
// (tagenv.vector_env), in the shape of EnvPool: one call steps the whole
// batch, results land in flat arrays with a leading batch dimension, and no
// Python object exists per agent.
//
// Episodes: batch b (b = 0, 1, ...) runs episodes b * N .. b * N + N - 1, env
// i episode b * N + i, each reset with EpisodeSeed(seed, episode) and the
// phase of the batch's first episode (the trainer's and VectorEnv's rules), so
// env i of the batch is the episode `envsim run --seed S` records as that
// episode.  Every episode lasts T slots, so the batch ends together; the step
// that ends it resets every env at once (same-step reset): the arrays then
// hold the next batch's first observations, and the final ones are kept
// apart (final_observations, final_states).
//
// Threads: with num_threads > 1 the environments are split into contiguous
// blocks stepped by a small pool of workers; each environment is independent
// and its random streams its own, so the results do not depend on the thread
// count.
#ifndef SERVICES_ENVSIM_PYTHON_BATCHED_ENV_H_
#define SERVICES_ENVSIM_PYTHON_BATCHED_ENV_H_

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "services/envsim/env/network_env.h"
#include "services/envsim/run/run_record.h"

namespace tag::envsim {

// The per-slot metrics the batch reports, in column order.
enum BatchMetric {
  kCoverage, kJain, kHandoffs, kEnergyEfficiency, kSumRate, kMinRate, kTotalPower, kReward,
  kAliveUavs, kNumBatchMetrics
};
const char* BatchMetricName(int metric);  // "coverage", "energy_efficiency_bps_per_w", ...

class BatchedEnv {
 public:
  // `phase` empty: each episode in its own phase under cfg.phase (the
  // paper's schedule), as `envsim run` plays it; otherwise that phase throughout.
  BatchedEnv(const SimConfig& cfg, int num_envs, uint64_t seed, int num_threads,
             std::optional<MobilityPhase> phase);
  ~BatchedEnv();
  BatchedEnv(const BatchedEnv&) = delete;
  BatchedEnv& operator=(const BatchedEnv&) = delete;

  int num_envs() const { return static_cast<int>(envs_.size()); }
  const rollout::EnvSpec& spec() const { return envs_.front().spec(); }
  int num_threads() const { return static_cast<int>(workers_.size()) + 1; }

  // An env serves one caller at a time: a Step or Reset that finds another
  // one running (from another thread) does nothing and says so.
  static constexpr const char* kBusyError =
      "another step() or reset() of this env is running in another thread: an env serves one "
      "thread at a time (give each thread an env of its own)";

  // Starts batch 0 (episodes 0 .. N - 1) again; false (`error` kBusyError)
  // if another call is running.
  bool Reset(std::string* error);
  // One slot of every environment; `actions` holds N * K_U actions, env-major,
  // each checked first (an error names the env, the agent and the value).
  // Returns false, with `error` set, without stepping anything on bad input,
  // or when another call is running (`*busy` set).
  bool Step(const int32_t* actions, std::string* error, bool* busy = nullptr);

  // Arrays of the last Step (or Reset), row-major.
  const std::vector<float>& observations() const { return obs_; }    // N x K x obs_dim
  const std::vector<float>& states() const { return state_; }        // N x state_dim
  const std::vector<double>& rewards() const { return reward_; }     // N
  const std::vector<uint8_t>& alive() const { return alive_; }       // N x K
  const std::vector<double>& metrics() const { return metrics_; }    // N x kNumBatchMetrics
  const std::vector<int64_t>& episodes() const { return episode_; }  // N: the episode running
  int slot() const { return envs_.front().slot(); }                   // slots done in this batch
  // Whether the last Step ended the batch (and reset it).
  bool batch_ended() const { return batch_ended_; }
  // When batch_ended(): the ended episodes' last observations, states,
  // alive flags and slot metrics, and their metrics.csv rows
  // (EpisodeAccumulator, without method/scenario); the arrays above are
  // then the next batch's first, as after Reset.
  const std::vector<float>& final_observations() const { return final_obs_; }
  const std::vector<float>& final_states() const { return final_state_; }
  const std::vector<uint8_t>& final_alive() const { return final_alive_; }
  const std::vector<double>& final_metrics() const { return final_metrics_; }
  const std::vector<rollout::EpisodeRow>& finished_episodes() const { return finished_; }

 private:
  void StartBatch();
  void StepRange(int begin, int end);  // steps envs [begin, end) and writes their outputs
  void WriteOutputs(int i);
  void WorkerLoop(int block);

  std::atomic<bool> in_call_{false};  // a Step or Reset is running
  std::vector<UavNetworkEnv> envs_;
  std::vector<EpisodeAccumulator> acc_;
  uint64_t seed_;
  std::optional<MobilityPhase> phase_;
  PhaseConfig schedule_;
  int64_t batch_ = 0;
  bool batch_ended_ = false;

  const int32_t* actions_ = nullptr;
  std::vector<std::vector<int>> env_actions_;
  std::vector<float> obs_, state_, final_obs_, final_state_;
  std::vector<double> reward_, metrics_, final_metrics_;
  std::vector<uint8_t> alive_, final_alive_;
  std::vector<int64_t> episode_;
  std::vector<rollout::EpisodeRow> finished_;

  // The pool: worker w steps block w + 1, the caller block 0.
  std::vector<std::thread> workers_;
  std::vector<int> block_begin_;  // num_threads + 1 bounds
  std::mutex mu_;
  std::condition_variable start_cv_, done_cv_;
  uint64_t generation_ = 0;
  int pending_ = 0;
  bool stopping_ = false;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_PYTHON_BATCHED_ENV_H_
