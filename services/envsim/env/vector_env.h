// VectorEnv: E environments stepped in lockstep, as one batch.
//
// Environment i of the batch that starts at episode n runs episode n + i:
// it is reset with EpisodeSeed(run_seed, n + i) (common/seeds.h), the seed
// every runner gives that episode (the in-process trainer, `envsim run`, the
// DDS service with any number of envsims).  Observations and actions are
// env-major: obs[(i * K_U + k) * obs_dim + d], actions[i * K_U + k].
#ifndef SERVICES_ENVSIM_ENV_VECTOR_ENV_H_
#define SERVICES_ENVSIM_ENV_VECTOR_ENV_H_

#include <cstdint>
#include <vector>

#include "common/seeds.h"
#include "services/envsim/env/network_env.h"

namespace tag::envsim {

class VectorEnv {
 public:
  VectorEnv(const SimConfig& cfg, int num_envs, uint64_t run_seed);

  int size() const { return static_cast<int>(envs_.size()); }
  const rollout::EnvSpec& spec() const { return envs_.front().spec(); }
  uint64_t run_seed() const { return run_seed_; }
  UavNetworkEnv& env(int i) { return envs_[i]; }
  const UavNetworkEnv& env(int i) const { return envs_[i]; }

  // Resets environment i for episode first_episode + i, in mobility phase `phase`.
  void Reset(int64_t first_episode, MobilityPhase phase);
  // Steps every environment; `actions` holds E * K_U entries.
  void Step(const std::vector<int>& actions, std::vector<StepResult>& results);
  bool IsDone() const { return envs_.front().IsDone(); }
  // Fails agent k in every environment (an actor process is gone).
  void FailUav(int agent);
  // Brings agent k back in every environment (its actor was restarted).
  void RecoverUav(int agent);

  void Observations(float* out) const;   // E * K_U * obs_dim
  void GlobalStates(float* out) const;   // E * state_dim

 private:
  std::vector<UavNetworkEnv> envs_;
  uint64_t run_seed_;
  std::vector<int> scratch_;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_ENV_VECTOR_ENV_H_
