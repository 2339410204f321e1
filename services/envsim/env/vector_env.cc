#include "services/envsim/env/vector_env.h"

namespace tag::envsim {

VectorEnv::VectorEnv(const SimConfig& cfg, int num_envs, uint64_t run_seed)
    : run_seed_(run_seed) {
  envs_.reserve(num_envs);
  for (int i = 0; i < num_envs; ++i) envs_.emplace_back(cfg);
}

void VectorEnv::Reset(int64_t first_episode, MobilityPhase phase) {
  for (int i = 0; i < size(); ++i) envs_[i].Reset(EpisodeSeed(run_seed_, first_episode + i), phase);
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

void VectorEnv::RecoverUav(int agent) {
  for (auto& e : envs_) e.RecoverUav(agent);
}

void VectorEnv::Observations(float* out) const {
  const int stride = spec().num_agents * spec().obs_dim;
  for (int i = 0; i < size(); ++i) envs_[i].Observations(out + i * stride);
}

void VectorEnv::GlobalStates(float* out) const {
  for (int i = 0; i < size(); ++i) envs_[i].GlobalState(out + i * spec().state_dim);
}

}  // namespace tag::envsim
