#include "services/envsim/env/step_record.h"

namespace tag::envsim {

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

void CaptureState(const VectorEnv& venv, StepRecord& rec) {
  const EnvSpec& spec = venv.spec();
  const int E = venv.size(), K = spec.num_agents, nd = CriticGraphLayout::kNeighbourDim;
  SizeStepRecord(rec, E, K, spec.obs_dim, spec.state_dim);
  venv.Observations(rec.obs.data());
  venv.GlobalStates(rec.global_state.data());
  for (int e = 0; e < E; ++e) {
    const UavNetworkEnv& env = venv.env(e);
    for (int k = 0; k < K; ++k) {
      const size_t i = static_cast<size_t>(e) * K + k;
      rec.alive[i] = env.UavAlive(k) ? 1 : 0;
      rec.acted[i] = rec.alive[i];
      env.CriticNeighbours(k, &rec.neighbours[i * K * nd], &rec.mask[i * K]);
    }
  }
}

}  // namespace tag::envsim
