// RolloutStep <-> StepRecord: the rollout fragment on the wire
// (idl/messages.proto) and in memory.  A receiver checks a step with
// wire::CheckRolloutStep (common/wire_checks.h) before it fills a record.
#ifndef COMMON_ROLLOUT_ROLLOUT_CODEC_H_
#define COMMON_ROLLOUT_ROLLOUT_CODEC_H_

#include <vector>

#include "common/rollout/episode_row.h"
#include "common/rollout/step_record.h"
#include "common/status.h"

namespace tag::msg {
class RolloutStep;
class EpisodeMetrics;
}  // namespace tag::msg

namespace tag::rollout {

void EncodeStep(const StepRecord& rec, bool final, msg::RolloutStep* out);
// Fills `rec` from a step that passed wire::CheckRolloutStep.
void FillStep(const msg::RolloutStep& in, StepRecord* rec);

void EncodeEpisode(const EpisodeRow& row, int64_t missed_actions, msg::EpisodeMetrics* out);
EpisodeRow DecodeEpisode(const msg::EpisodeMetrics& in);

}  // namespace tag::rollout

#endif  // COMMON_ROLLOUT_ROLLOUT_CODEC_H_
