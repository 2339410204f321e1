// StepRecord: one slot of a VectorEnv as a learner needs it, the payload of a
// rollout fragment.  The in-process trainer and the envsim service fill it
// the same way (CaptureState), and the learner turns records into a Rollout
// (services/learner/mappo/rollout.h), so both paths train on identical data.
//
// Layout (E environments, K agents): obs[(e*K + k)*obs_dim], global_state
// [e*state_dim], neighbours[((e*K + k)*K + s)*11] (kNeighbourDim), mask[(e*K + k)*K + s],
// alive[e*K + k] (the UAV is up at this slot), acted[e*K + k] (its action came
// from the policy: alive, and not late in a distributed run), actions/log_probs[e*K + k],
// rewards[e] (the shared reward of the slot just stepped).
#ifndef SERVICES_ENVSIM_ENV_STEP_RECORD_H_
#define SERVICES_ENVSIM_ENV_STEP_RECORD_H_

#include <cstdint>
#include <vector>

#include "services/envsim/env/vector_env.h"

namespace tag::envsim {

struct StepRecord {
  int num_envs = 0, num_agents = 0, obs_dim = 0, state_dim = 0;
  int neighbour_dim = CriticGraphLayout::kNeighbourDim;
  std::vector<float> obs, global_state, neighbours, mask;
  std::vector<uint8_t> alive;
  std::vector<uint8_t> acted;
  std::vector<int> actions;
  std::vector<float> log_probs;
  std::vector<float> rewards;
};

// Sets the sizes and resizes every field for E environments of K agents
// (zeros; alive 1; actions hover).
void SizeStepRecord(StepRecord& rec, int num_envs, int num_agents, int obs_dim, int state_dim);

// Fills obs, global_state, neighbours, mask, alive and acted (= alive) from the current state
// of `venv` (actions, log_probs and rewards are sized, not filled).
void CaptureState(const VectorEnv& venv, StepRecord& rec);

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_ENV_STEP_RECORD_H_
