#include "services/learner/mappo/rollout.h"

#include <algorithm>

namespace tag::learn {

void Rollout::Resize(int t, int e, int k) {
  T = t;
  E = e;
  K = k;
  const size_t n = static_cast<size_t>(T) * E * K, n1 = static_cast<size_t>(T + 1) * E * K;
  obs.assign(n * obs_dim, 0.0f);
  actions.assign(n, 0);
  log_probs.assign(n, 0.0f);
  rewards.assign(static_cast<size_t>(T) * E, 0.0f);
  alive.assign(n1, 0);
  acted.assign(n, 0);
  ego.assign(ego_dim ? n1 * ego_dim : 0, 0.0f);
  neighbours.assign(ego_dim ? n1 * slots * neighbour_dim : 0, 0.0f);
  mask.assign(ego_dim ? n1 * slots : 0, 0.0f);
  flat.assign(flat_dim ? n1 * flat_dim : 0, 0.0f);
}

RolloutBuilder::RolloutBuilder(CriticArch critic, int T, int E, int K, int obs_dim, int state_dim,
                               CriticView view)
    : tag_(critic == CriticArch::kTag), view_(view), state_dim_(state_dim) {
  r_.obs_dim = obs_dim;
  if (tag_) {
    r_.ego_dim = EgoDim(K, obs_dim, state_dim);
    r_.slots = rollout::CriticGraphLayout::Slots(K);
    r_.neighbour_dim = rollout::CriticGraphLayout::kNeighbourDim;
  } else {
    r_.flat_dim = FlatDim(K, obs_dim, state_dim);
  }
  r_.Resize(T, E, K);
}

void RolloutBuilder::Reset() { r_.Resize(r_.T, r_.E, r_.K); }

void RolloutBuilder::AddRow(int t, int env_offset, const rollout::StepRecord& rec) {
  Rollout& r = r_;
  const int K = r.K, od = r.obs_dim, sd = state_dim_, nd = r.neighbour_dim;
  for (int e = 0; e < rec.num_envs; ++e) {
    const int ge = env_offset + e;
    const float* state = &rec.global_state[static_cast<size_t>(e) * sd];
    const float* env_obs = &rec.obs[static_cast<size_t>(e) * K * od];
    if (t < r.T) r.rewards[static_cast<size_t>(t) * r.E + ge] = rec.rewards[e];
    for (int k = 0; k < K; ++k) {
      const size_t i = (static_cast<size_t>(t) * r.E + ge) * K + k;
      const size_t src = static_cast<size_t>(e) * K + k;
      r.alive[i] = rec.alive[src];
      if (t < r.T) {
        std::copy_n(env_obs + k * od, od, &r.obs[i * od]);
        r.actions[i] = rec.actions[src];
        r.log_probs[i] = rec.log_probs[src];
        r.acted[i] = rec.alive[src] && rec.acted[src];
      }
      if (tag_) {
        float* ego = &r.ego[i * r.ego_dim];
        std::fill_n(ego, r.ego_dim, 0.0f);
        if (rec.alive[src]) {
          std::copy_n(env_obs + k * od, od, ego);
          std::copy_n(state, sd, ego + od);
          ego[od + sd + k] = 1.0f;
        }
        const float* nb = &rec.neighbours[src * K * nd];
        std::copy_n(nb, K * nd, &r.neighbours[i * r.slots * nd]);
        float* mask = &r.mask[i * r.slots];
        for (int s = 0; s < K; ++s)
          mask[s] = rec.mask[src * K + s] *
                    (view_.in_range ? nb[s * nd + rollout::CriticGraphLayout::kInRange] : 1.0f);
      } else {
        float* f = &r.flat[i * r.flat_dim];
        if (view_.agent_specific) {
          constexpr int kPer = rollout::GlobalStateLayout::kPerUav;
          for (int j = 0; j < K; ++j) {  // agent (k + j) mod K in place j
            const int other = (k + j) % K;
            std::copy_n(env_obs + other * od, od, f + j * od);
            std::copy_n(state + other * kPer, kPer, f + K * od + j * kPer);
          }
          std::copy(state + K * kPer, state + sd, f + K * od + K * kPer);
        } else {
          std::copy_n(env_obs, K * od, f);
          std::copy_n(state, sd, f + K * od);
        }
        std::fill_n(f + K * od + sd, K, 0.0f);
        f[K * od + sd + k] = 1.0f;
      }
    }
  }
}

}  // namespace tag::learn
