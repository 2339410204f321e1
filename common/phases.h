// The users' mobility phases and the paper's three-phase schedule by episode
// index.  The simulator moves users by the phase; the in-process trainer and
// the learner service pick each iteration's phase from the same schedule.
#ifndef COMMON_PHASES_H_
#define COMMON_PHASES_H_

#include <string>

#include "common/status.h"

namespace tag {

enum class MobilityPhase { kStandard, kMerging, kEvacuation };

// "standard", "merging" or "evacuation".
const char* PhaseName(MobilityPhase phase);
// The inverse of PhaseName; error naming the three for anything else.
StatusOr<MobilityPhase> ParsePhase(const std::string& name);

struct PhaseConfig {  // the paper's three-phase training schedule, by episode index
  int merging_from_episode = 1600;
  int evacuation_from_episode = 3300;
};

// The phase of episode `episode` of a run (0-based).
MobilityPhase PhaseForEpisode(int64_t episode, const PhaseConfig& cfg);

}  // namespace tag

#endif  // COMMON_PHASES_H_
