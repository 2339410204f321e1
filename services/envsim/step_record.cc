#include "services/envsim/step_record.h"

namespace tag::envsim {

void CaptureState(const VectorEnv& venv, StepRecord& rec) {
  const EnvSpec& spec = venv.spec();
  const int E = venv.size(), K = spec.num_agents, nd = CriticGraphLayout::kNeighbourDim;
  rec.num_envs = E;
  rec.num_agents = K;
  rec.obs_dim = spec.obs_dim;
  rec.state_dim = spec.state_dim;
  rec.neighbour_dim = nd;
  rec.obs.resize(static_cast<size_t>(E) * K * spec.obs_dim);
  rec.global_state.resize(static_cast<size_t>(E) * spec.state_dim);
  rec.neighbours.resize(static_cast<size_t>(E) * K * K * nd);
  rec.mask.resize(static_cast<size_t>(E) * K * K);
  rec.alive.resize(static_cast<size_t>(E) * K);
  rec.actions.assign(static_cast<size_t>(E) * K, kHoverAction);
  rec.log_probs.assign(static_cast<size_t>(E) * K, 0.0f);
  rec.rewards.assign(E, 0.0f);
  venv.Observations(rec.obs.data());
  venv.GlobalStates(rec.global_state.data());
  for (int e = 0; e < E; ++e) {
    const UavNetworkEnv& env = venv.env(e);
    for (int k = 0; k < K; ++k) {
      const size_t i = static_cast<size_t>(e) * K + k;
      rec.alive[i] = env.UavAlive(k) ? 1 : 0;
      env.CriticNeighbours(k, &rec.neighbours[i * K * nd], &rec.mask[i * K]);
    }
  }
}

}  // namespace tag::envsim
