// RunFence: one writer per run folder.  A learner that opens a run folder
// claims it by writing its own token into `learner.fence`; the latest claim
// wins.  Before every write to the folder the learner checks that the fence
// still holds its token: a learner taken over by its standby while it was
// only cut off (a network partition, not a death) finds the standby's
// token there and stops without writing, instead of appending to the
// metrics and checkpoints the standby now owns.  Plain files, so it works
// across hosts that share the folder (a Kubernetes volume) and needs no DDS.
#ifndef SERVICES_LEARNER_RUN_RUN_FENCE_H_
#define SERVICES_LEARNER_RUN_RUN_FENCE_H_

#include <chrono>
#include <string>

#include "common/status.h"

namespace tag::learn {

class RunFence {
 public:
  static constexpr const char* kFileName = "learner.fence";
  // How long a claim waits when it takes the folder from a holder that did
  // not release it (killed, or alive and cut off): longer than the holder
  // needs to notice (it checks before each write and every 0.2 s while it
  // waits for a rollout) and to finish a write it had begun.
  static constexpr std::chrono::milliseconds kTakeoverGrace{1000};

  struct Claimed {
    std::string taken_from;  // the previous holder, if it had not released the folder
    bool waited = false;     // the claim waited the grace for it
  };
  // Claims `run_dir` for this process (a fresh token: host, pid, random).
  // Taking the folder from a holder that had not released it, the claim
  // waits `grace` before returning, unless that holder ran on this host and
  // its process is gone (a restart after a crash need not wait).
  static StatusOr<RunFence> Claim(const std::string& run_dir,
                                  std::chrono::milliseconds grace = kTakeoverGrace,
                                  Claimed* claimed = nullptr);

  // Ok while the folder is still this process's; otherwise an error naming
  // the holder (the caller must then write nothing more to the folder).
  Status Check() const;
  // Marks the folder released (a clean end): the next claim need not wait.
  // Does nothing if another process holds it.
  void Release() const;

  const std::string& token() const { return token_; }

 private:
  std::string path_, token_;
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_RUN_RUN_FENCE_H_
