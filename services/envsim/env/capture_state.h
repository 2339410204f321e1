// CaptureState: a VectorEnv's current state as a rollout::StepRecord (the
// rollout contract, common/rollout/step_record.h), the one way the trainer
// and the envsim service fill the records a learner trains on.
#ifndef SERVICES_ENVSIM_ENV_CAPTURE_STATE_H_
#define SERVICES_ENVSIM_ENV_CAPTURE_STATE_H_

#include "common/rollout/step_record.h"
#include "services/envsim/env/vector_env.h"

namespace tag::envsim {

// Fills obs, global_state, neighbours, mask, alive and acted (= alive) from the current state
// of `venv` (actions, log_probs and rewards are sized, not filled).
void CaptureState(const VectorEnv& venv, rollout::StepRecord& rec);

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_ENV_CAPTURE_STATE_H_
