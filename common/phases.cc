#include "common/phases.h"

namespace tag {

StatusOr<MobilityPhase> ParsePhase(const std::string& name) {
  if (name == "standard") return MobilityPhase::kStandard;
  if (name == "merging") return MobilityPhase::kMerging;
  if (name == "evacuation") return MobilityPhase::kEvacuation;
  return Status::Error("unknown phase '" + name + "' (expected standard, merging or evacuation)");
}

const char* PhaseName(MobilityPhase phase) {
  switch (phase) {
    case MobilityPhase::kStandard: return "standard";
    case MobilityPhase::kMerging: return "merging";
    case MobilityPhase::kEvacuation: return "evacuation";
  }
  return "standard";
}

MobilityPhase PhaseForEpisode(int64_t episode, const PhaseConfig& cfg) {
  if (episode >= cfg.evacuation_from_episode) return MobilityPhase::kEvacuation;
  if (episode >= cfg.merging_from_episode) return MobilityPhase::kMerging;
  return MobilityPhase::kStandard;
}

}  // namespace tag
