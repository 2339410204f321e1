#include "common/rollout/step_record.h"

#include <cstddef>

namespace tag::rollout {

void SizeStepRecord(StepRecord& rec, int E, int K, int obs_dim, int state_dim) {
  const int nd = CriticGraphLayout::kNeighbourDim;
  rec.num_envs = E;
  rec.num_agents = K;
  rec.obs_dim = obs_dim;
  rec.state_dim = state_dim;
  rec.neighbour_dim = nd;
  rec.obs.assign(static_cast<size_t>(E) * K * obs_dim, 0.0f);
  rec.global_state.assign(static_cast<size_t>(E) * state_dim, 0.0f);
  rec.neighbours.assign(static_cast<size_t>(E) * K * K * nd, 0.0f);
  rec.mask.assign(static_cast<size_t>(E) * K * K, 0.0f);
  rec.alive.assign(static_cast<size_t>(E) * K, 1);
  rec.acted.assign(static_cast<size_t>(E) * K, 1);
  rec.actions.assign(static_cast<size_t>(E) * K, kHoverAction);
  rec.log_probs.assign(static_cast<size_t>(E) * K, 0.0f);
  rec.rewards.assign(E, 0.0f);
}

}  // namespace tag::rollout
