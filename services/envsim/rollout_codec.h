// RolloutStep <-> StepRecord: the rollout fragment on the wire
// (idl/messages.proto) and in memory.  Decoding checks every size against
// the shape the receiver expects and says what is wrong.
#ifndef SERVICES_ENVSIM_ROLLOUT_CODEC_H_
#define SERVICES_ENVSIM_ROLLOUT_CODEC_H_

#include <vector>

#include "common/status.h"
#include "services/envsim/run_record.h"
#include "services/envsim/step_record.h"

namespace tag::msg {
class RolloutStep;
class EpisodeMetrics;
}  // namespace tag::msg

namespace tag::envsim {

void EncodeStep(const StepRecord& rec, bool final, msg::RolloutStep* out);
// Checks that `in` has `num_envs` x `num_agents` entries of `obs_dim` /
// `state_dim` (the final step carries no actions), actions in range and
// every number finite: what a step must be before anything reads it.
Status ValidateStep(const msg::RolloutStep& in, int num_envs, int num_agents, int obs_dim,
                    int state_dim);
// Fills `rec` from a step that passed ValidateStep.
void FillStep(const msg::RolloutStep& in, StepRecord* rec);

void EncodeEpisode(const EpisodeRow& row, int64_t missed_actions, msg::EpisodeMetrics* out);
EpisodeRow DecodeEpisode(const msg::EpisodeMetrics& in);

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_ROLLOUT_CODEC_H_
