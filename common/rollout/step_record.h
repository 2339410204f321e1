// StepRecord: one slot of E environments as a learner needs it, the payload
// of a rollout fragment (common/rollout/rollout_codec.h puts it on the wire).
// The in-process trainer and the envsim service fill it the same way
// (services/envsim/env/capture_state.h), and the learner turns records into
// a Rollout (services/learner/mappo/rollout.h), so both paths train on
// identical data.
//
// Layout (E environments, K agents): obs[(e*K + k)*obs_dim], global_state
// [e*state_dim], neighbours[((e*K + k)*K + s)*11] (kNeighbourDim), mask[(e*K + k)*K + s],
// alive[e*K + k] (the UAV is up at this slot), acted[e*K + k] (its action came
// from the policy: alive, and not late in a distributed run), actions/log_probs[e*K + k],
// rewards[e] (the shared reward of the slot just stepped).
#ifndef COMMON_ROLLOUT_STEP_RECORD_H_
#define COMMON_ROLLOUT_STEP_RECORD_H_

#include <cstdint>
#include <vector>

#include "common/rollout/env_spec.h"

namespace tag::rollout {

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

}  // namespace tag::rollout

#endif  // COMMON_ROLLOUT_STEP_RECORD_H_
