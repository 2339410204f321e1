// The files of a training run's checkpoints and exported policy, shared by
// the MAPPO TrainingSession and the QMIX trainer.
//   <run>/checkpoints/ckpt-<episodes done>.pt   newest complete one resumes
//   <run>/policy.tagw                           the newest weights (PolicyBlob)
#ifndef SERVICES_LEARNER_RUN_CHECKPOINT_FILES_H_
#define SERVICES_LEARNER_RUN_CHECKPOINT_FILES_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "common/policy.h"
#include "common/status.h"

namespace tag::learn {

// ckpt-*.pt files of `dir`, newest (most episodes) first.
std::vector<std::filesystem::path> CheckpointsNewestFirst(const std::filesystem::path& dir);
// The path of the checkpoint after `episodes_done` episodes.
std::filesystem::path CheckpointPath(const std::filesystem::path& dir, int64_t episodes_done);
// Deletes all but the newest `keep` checkpoints.
void KeepNewestCheckpoints(const std::filesystem::path& dir, size_t keep);
// Sets an unreadable checkpoint aside (renamed *.bad), never deleting it.
void SetAsideCheckpoint(const std::filesystem::path& path);

// Writes <run_dir>/policy.tagw atomically (temp file, then rename).
Status WritePolicyFile(const std::string& run_dir, const PolicyWeights& w);
// Writes a PolicyBlob file at `path` atomically.
Status WritePolicyBlobFile(const std::string& path, const PolicyWeights& w);
std::string PolicyFilePath(const std::string& run_dir);

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_RUN_CHECKPOINT_FILES_H_
