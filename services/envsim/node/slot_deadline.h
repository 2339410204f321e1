// A slot's deadline for the actors' answers that does not count the time
// envsim itself was not running.  Measured in wall time alone, the deadline
// passes while envsim is stopped (a SIGSTOP shorter than the DDS lease, a
// starved CPU): the actors' answers are then waiting, on time, in the
// transport, but after SIGCONT envsim's loop can look at the clock before
// Fast DDS's receive thread has delivered them, take them for missed and
// hover those UAVs, which changes the run (seen in launcher_supervisor).
#pragma once

#include <algorithm>
#include <chrono>

namespace tag::envsim {

class SlotDeadline {
 public:
  using Clock = std::chrono::steady_clock;
  // Woken later than asked by more than this: the process was not running.
  static constexpr Clock::duration kStallTolerance = std::chrono::milliseconds(100);

  SlotDeadline(Clock::time_point start, Clock::duration budget)
      : deadline_(start + budget), last_seen_(start) {}

  // Whether the deadline has passed at `now` (one call a loop turn); a stall
  // since the last call (time beyond the wait asked for and the tolerance)
  // moves the deadline on by its length.
  bool Passed(Clock::time_point now) {
    const Clock::duration stalled = now - last_seen_ - asked_;
    if (stalled > kStallTolerance) deadline_ += stalled;
    last_seen_ = now;
    asked_ = Clock::duration::zero();
    return now >= deadline_;
  }

  // The wait to ask for after a Passed(now) that was false: what is left,
  // at most `cap`.
  Clock::duration NextWait(Clock::time_point now, Clock::duration cap) {
    asked_ = std::min(deadline_ - now, cap);
    return asked_;
  }

 private:
  Clock::time_point deadline_;
  Clock::time_point last_seen_;
  Clock::duration asked_ = Clock::duration::zero();
};

}  // namespace tag::envsim
