// VectorEnv: E environments stepped in lockstep, as one batch.
//
// Environment i of episode n is reset with seed EpisodeSeed(base_seed + i, n),
// so every environment has its own reproducible stream (EnvPool's
// base_seed + env_id).  Observations and actions are env-major:
// obs[(i * K_U + k) * obs_dim + d], actions[i * K_U + k].
#ifndef SERVICES_ENVSIM_VECTOR_ENV_H_
#define SERVICES_ENVSIM_VECTOR_ENV_H_

#include <cstdint>
#include <vector>

#include "services/envsim/network_env.h"

namespace tag::envsim {

// Mixes an environment's seed with an episode index (splitmix64 finaliser).
uint64_t EpisodeSeed(uint64_t env_seed, uint64_t episode);

class VectorEnv {
 public:
  VectorEnv(const SimConfig& cfg, int num_envs, uint64_t base_seed);

  int size() const { return static_cast<int>(envs_.size()); }
  const EnvSpec& spec() const { return envs_.front().spec(); }
  UavNetworkEnv& env(int i) { return envs_[i]; }
  const UavNetworkEnv& env(int i) const { return envs_[i]; }

  // Resets every environment for episode `episode` in mobility phase `phase`.
  void Reset(uint64_t episode, MobilityPhase phase);
  // Steps every environment; `actions` holds E * K_U entries.
  void Step(const std::vector<int>& actions, std::vector<StepResult>& results);
  bool IsDone() const { return envs_.front().IsDone(); }
  // Fails agent k in every environment (an actor process is gone).
  void FailUav(int agent);

  void Observations(float* out) const;   // E * K_U * obs_dim
  void GlobalStates(float* out) const;   // E * state_dim

 private:
  std::vector<UavNetworkEnv> envs_;
  uint64_t base_seed_;
  std::vector<int> scratch_;
};

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_VECTOR_ENV_H_
