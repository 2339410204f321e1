// RolloutStep <-> StepRecord: the rollout fragment on the wire
// (idl/messages.proto) and in memory.  A receiver checks a step with
// wire::CheckRolloutStep (common/wire_checks.h) before it fills a record.
#ifndef SERVICES_ENVSIM_NODE_ROLLOUT_CODEC_H_
#define SERVICES_ENVSIM_NODE_ROLLOUT_CODEC_H_

#include <vector>

#include "common/status.h"
#include "services/envsim/run/run_record.h"
#include "services/envsim/env/step_record.h"

namespace tag::msg {
class RolloutStep;
class EpisodeMetrics;
}  // namespace tag::msg

namespace tag::envsim {

void EncodeStep(const StepRecord& rec, bool final, msg::RolloutStep* out);
// Fills `rec` from a step that passed wire::CheckRolloutStep.
void FillStep(const msg::RolloutStep& in, StepRecord* rec);

void EncodeEpisode(const EpisodeRow& row, int64_t missed_actions, msg::EpisodeMetrics* out);
EpisodeRow DecodeEpisode(const msg::EpisodeMetrics& in);

}  // namespace tag::envsim

#endif  // SERVICES_ENVSIM_NODE_ROLLOUT_CODEC_H_
