#include "services/envsim/env/capture_state.h"

namespace tag::envsim {

void CaptureState(const VectorEnv& venv, rollout::StepRecord& rec) {
  const rollout::EnvSpec& spec = venv.spec();
  const int E = venv.size(), K = spec.num_agents, nd = rollout::CriticGraphLayout::kNeighbourDim;
  rollout::SizeStepRecord(rec, E, K, spec.obs_dim, spec.state_dim);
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
