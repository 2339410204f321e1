// Runs a controller for whole episodes and records them in a run folder, as
// every method's runs are recorded: a built-in one (kmeans / hover / random)
// or a trained policy run greedily (the resilience test of trained methods).
#ifndef SERVICES_ENVSIM_RUN_BASELINE_RUNNER_H_
#define SERVICES_ENVSIM_RUN_BASELINE_RUNNER_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>
#include <string>

#include "common/status.h"
#include "services/envsim/env/sim_config.h"
#include "services/envsim/run/controllers.h"
#include "services/envsim/run/run_record.h"

namespace tag::envsim {

struct BaselineRunOptions {
  std::string controller = "kmeans";  // kmeans, hover, random or policy
  std::optional<PolicyWeights> policy;  // controller "policy": the weights
  bool sample = false;                  // controller "policy": sample, not greedy
  std::string method;                   // the CSVs' method (default: the controller)
  std::vector<int> user_slots;          // slots whose users go to users.csv
  int episodes = 1;
  uint64_t seed = 0;
  // "schedule": the phase of each episode index by config.phase; or a fixed phase.
  std::string phase = "schedule";
  bool write_trace = true;
};

// Called after every slot (for live printing); may be empty.
using SlotCallback = std::function<void(int64_t episode, const StepResult&, const UavNetworkEnv&)>;
using EpisodeCallback = std::function<void(const rollout::EpisodeRow&)>;

Status RunBaseline(const SimConfig& cfg, const BaselineRunOptions& opt, RunFolder& run,
                   const SlotCallback& on_slot, const EpisodeCallback& on_episode);

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_RUN_BASELINE_RUNNER_H_
