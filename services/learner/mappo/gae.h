// Generalised Advantage Estimation (Schulman et al. 2016) over a MAPPO
// rollout, with death masking.  No LibTorch: plain arrays, unit-testable.
//
// Shapes: T slots, E environments, K agents.  rewards[t*E + e] (shared by the
// agents); values and alive have T + 1 rows: values[(t*E + e)*K + k] is V_k at
// the decision of slot t, row T the state after the last slot (the bootstrap:
// an episode's end at T is a time limit, not a terminal state).
// alive[...] is 1 where agent k acted at slot t.
//
// An agent that is dead at slot t gets advantage 0 (no loss from it).  An
// agent alive at t but dead at t + 1 (it failed) bootstraps from the mean
// value of the agents alive at t + 1: the reward is shared, so they estimate
// the same team return; with no agent left the bootstrap is 0.
#ifndef SERVICES_LEARNER_MAPPO_GAE_H_
#define SERVICES_LEARNER_MAPPO_GAE_H_

#include <cstdint>

namespace tag::learn {

void ComputeGae(int T, int E, int K, const float* rewards, const float* values,
                const uint8_t* alive, float gamma, float lambda, float* advantages,
                float* returns);

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_MAPPO_GAE_H_
