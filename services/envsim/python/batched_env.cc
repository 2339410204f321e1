#include "services/envsim/python/batched_env.h"

#include <algorithm>
#include <string>

#include "common/agent_interface.h"
#include "common/seeds.h"

namespace tag::envsim {

const char* BatchMetricName(int metric) {
  static const char* const kNames[kNumBatchMetrics] = {
      "coverage", "jain",          "handoffs", "energy_efficiency_bps_per_w", "sum_rate_bps",
      "min_rate_bps", "total_power_w", "reward", "alive_uavs"};
  return metric >= 0 && metric < kNumBatchMetrics ? kNames[metric] : "";
}

BatchedEnv::BatchedEnv(const SimConfig& cfg, int num_envs, uint64_t seed, int num_threads,
                       std::optional<MobilityPhase> phase)
    : acc_(num_envs),
      seed_(seed),
      phase_(phase),
      schedule_(cfg.phase),
      env_actions_(num_envs) {
  envs_.reserve(num_envs);
  for (int i = 0; i < num_envs; ++i) envs_.emplace_back(cfg);
  const rollout::EnvSpec& s = spec();
  obs_.assign(static_cast<size_t>(num_envs) * s.num_agents * s.obs_dim, 0.0f);
  state_.assign(static_cast<size_t>(num_envs) * s.state_dim, 0.0f);
  final_obs_ = obs_;
  final_state_ = state_;
  reward_.assign(num_envs, 0.0);
  metrics_.assign(static_cast<size_t>(num_envs) * kNumBatchMetrics, 0.0);
  alive_.assign(static_cast<size_t>(num_envs) * s.num_agents, 0);
  final_alive_ = alive_;
  final_metrics_ = metrics_;
  episode_.assign(num_envs, 0);
  for (auto& a : env_actions_) a.assign(s.num_agents, kHoverAction);
  // Contiguous blocks, one per thread; never more threads than environments.
  const int threads = std::clamp(num_threads, 1, num_envs);
  for (int t = 0; t <= threads; ++t) block_begin_.push_back(t * num_envs / threads);
  for (int w = 1; w < threads; ++w) workers_.emplace_back(&BatchedEnv::WorkerLoop, this, w);
  StartBatch();
}

BatchedEnv::~BatchedEnv() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  start_cv_.notify_all();
  for (std::thread& t : workers_) t.join();
}

namespace {
// Holds `flag` for one call, if no other call holds it.
class OneCall {
 public:
  explicit OneCall(std::atomic<bool>& flag) : flag_(flag) {
    bool expected = false;
    held_ = flag_.compare_exchange_strong(expected, true);
  }
  ~OneCall() {
    if (held_) flag_ = false;
  }
  bool held() const { return held_; }

 private:
  std::atomic<bool>& flag_;
  bool held_ = false;
};
}  // namespace

bool BatchedEnv::Reset(std::string* error) {
  const OneCall call(in_call_);
  if (!call.held()) {
    *error = kBusyError;
    return false;
  }
  batch_ = 0;
  StartBatch();
  batch_ended_ = false;
  return true;
}

void BatchedEnv::StartBatch() {
  const int64_t first = batch_ * num_envs();
  for (int i = 0; i < num_envs(); ++i) {
    episode_[i] = first + i;
    // Each episode in its own phase: at a schedule boundary a batch mixes two.
    const MobilityPhase phase = phase_ ? *phase_ : PhaseForEpisode(first + i, schedule_);
    envs_[i].Reset(EpisodeSeed(seed_, static_cast<uint64_t>(first + i)), phase);
    acc_[i] = EpisodeAccumulator();
    WriteOutputs(i);
    std::fill_n(metrics_.begin() + static_cast<size_t>(i) * kNumBatchMetrics, kNumBatchMetrics,
                0.0);
    reward_[i] = 0.0;
  }
}

bool BatchedEnv::Step(const int32_t* actions, std::string* error, bool* busy) {
  const OneCall call(in_call_);
  if (busy) *busy = !call.held();
  if (!call.held()) {
    *error = kBusyError;
    return false;
  }
  const int k_u = spec().num_agents;
  for (int i = 0; i < num_envs(); ++i)
    for (int k = 0; k < k_u; ++k) {
      const int32_t a = actions[i * k_u + k];
      if (a < 0 || a >= kNumActions) {
        *error = "actions[" + std::to_string(i) + ", " + std::to_string(k) + "] = " +
                 std::to_string(a) + " is not an action (0.." + std::to_string(kNumActions - 1) +
                 ")";
        return false;
      }
    }
  actions_ = actions;
  if (workers_.empty()) {
    StepRange(0, num_envs());
  } else {
    {
      std::lock_guard<std::mutex> lock(mu_);
      pending_ = static_cast<int>(workers_.size());
      ++generation_;
    }
    start_cv_.notify_all();
    StepRange(block_begin_[0], block_begin_[1]);
    std::unique_lock<std::mutex> lock(mu_);
    done_cv_.wait(lock, [this] { return pending_ == 0; });
  }
  batch_ended_ = envs_.front().IsDone();
  if (batch_ended_) {
    final_obs_ = obs_;
    final_state_ = state_;
    final_alive_ = alive_;
    final_metrics_ = metrics_;
    finished_.clear();
    for (int i = 0; i < num_envs(); ++i) {
      rollout::EpisodeRow row = acc_[i].Finish();
      row.episode = episode_[i];
      row.seed = seed_;
      finished_.push_back(row);
    }
    ++batch_;
    // The new batch's first observations and metrics replace the final
    // ones (kept in final_*); the rewards of the slot that ended it stay.
    const std::vector<double> reward = reward_;
    StartBatch();
    reward_ = reward;
  }
  return true;
}

void BatchedEnv::StepRange(int begin, int end) {
  const int k_u = spec().num_agents;
  for (int i = begin; i < end; ++i) {
    std::vector<int>& a = env_actions_[i];
    for (int k = 0; k < k_u; ++k) a[k] = actions_[i * k_u + k];
    const StepResult r = envs_[i].Step(a);
    acc_[i].Add(r);
    const SlotMetrics& m = r.metrics;
    double* row = metrics_.data() + static_cast<size_t>(i) * kNumBatchMetrics;
    row[kCoverage] = m.coverage;
    row[kJain] = m.jain;
    row[kHandoffs] = m.handoffs;
    row[kEnergyEfficiency] = m.energy_efficiency_bps_per_w;
    row[kSumRate] = m.sum_rate_bps;
    row[kMinRate] = m.min_rate_bps;
    row[kTotalPower] = m.total_power_w;
    row[kReward] = m.reward;
    row[kAliveUavs] = m.alive_uavs;
    reward_[i] = m.reward;
    WriteOutputs(i);
  }
}

void BatchedEnv::WriteOutputs(int i) {
  const rollout::EnvSpec& s = spec();
  envs_[i].Observations(obs_.data() + static_cast<size_t>(i) * s.num_agents * s.obs_dim);
  envs_[i].GlobalState(state_.data() + static_cast<size_t>(i) * s.state_dim);
  for (int k = 0; k < s.num_agents; ++k)
    alive_[static_cast<size_t>(i) * s.num_agents + k] = envs_[i].UavAlive(k) ? 1 : 0;
}

void BatchedEnv::WorkerLoop(int block) {
  uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mu_);
      start_cv_.wait(lock, [&] { return stopping_ || generation_ != seen; });
      if (stopping_) return;
      seen = generation_;
    }
    StepRange(block_begin_[block], block_begin_[block + 1]);
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (--pending_ == 0) done_cv_.notify_one();
    }
  }
}

}  // namespace tag::envsim
