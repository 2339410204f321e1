#include "services/envsim/vector_env.h"

namespace tag::envsim {

uint64_t EpisodeSeed(uint64_t env_seed, uint64_t episode) {
  uint64_t z = env_seed * 0x9E3779B97F4A7C15ULL + episode + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

VectorEnv::VectorEnv(const SimConfig& cfg, int num_envs, uint64_t base_seed)
    : base_seed_(base_seed) {
  envs_.reserve(num_envs);
  for (int i = 0; i < num_envs; ++i) envs_.emplace_back(cfg);
}

void VectorEnv::Reset(uint64_t episode, MobilityPhase phase) {
  for (int i = 0; i < size(); ++i) envs_[i].Reset(EpisodeSeed(base_seed_ + i, episode), phase);
}

void VectorEnv::Step(const std::vector<int>& actions, std::vector<StepResult>& results) {
  const int k = spec().num_agents;
  results.resize(envs_.size());
  scratch_.resize(k);
  for (int i = 0; i < size(); ++i) {
    std::copy(actions.begin() + i * k, actions.begin() + (i + 1) * k, scratch_.begin());
    results[i] = envs_[i].Step(scratch_);
  }
}

void VectorEnv::FailUav(int agent) {
  for (auto& e : envs_) e.FailUav(agent);
}

void VectorEnv::Observations(float* out) const {
  const int stride = spec().num_agents * spec().obs_dim;
  for (int i = 0; i < size(); ++i) envs_[i].Observations(out + i * stride);
}

void VectorEnv::GlobalStates(float* out) const {
  for (int i = 0; i < size(); ++i) envs_[i].GlobalState(out + i * spec().state_dim);
}

}  // namespace tag::envsim
