// envsim's deadline for a slot's answers: wall time, less the time envsim
// itself was stopped.  The times are hand-placed; with 50 ms waits and a
// 250 ms budget the deadline passes at t0 + 250 ms unless envsim stalls.
#include "services/envsim/node/slot_deadline.h"

#include <gtest/gtest.h>

namespace tag::envsim {
namespace {

using std::chrono::milliseconds;
using Clock = SlotDeadline::Clock;

const Clock::time_point t0{};  // any point: only differences count

TEST(SlotDeadlineTest, WithoutAStallItPassesAfterTheBudget) {
  SlotDeadline deadline(t0, milliseconds(250));
  for (int ms = 0; ms < 250; ms += 50) {
    ASSERT_FALSE(deadline.Passed(t0 + milliseconds(ms))) << ms;
    EXPECT_EQ(deadline.NextWait(t0 + milliseconds(ms), milliseconds(50)), milliseconds(50));
  }
  EXPECT_TRUE(deadline.Passed(t0 + milliseconds(250)));
}

TEST(SlotDeadlineTest, TheLastWaitIsWhatIsLeft) {
  SlotDeadline deadline(t0, milliseconds(250));
  ASSERT_FALSE(deadline.Passed(t0 + milliseconds(80)));
  ASSERT_EQ(deadline.NextWait(t0 + milliseconds(80), milliseconds(50)), milliseconds(50));
  ASSERT_FALSE(deadline.Passed(t0 + milliseconds(230)));  // 100 ms late: the tolerance
  EXPECT_EQ(deadline.NextWait(t0 + milliseconds(230), milliseconds(50)), milliseconds(20));
  EXPECT_TRUE(deadline.Passed(t0 + milliseconds(250)));
}

TEST(SlotDeadlineTest, TimeStoppedDoesNotCount) {
  // Asked to wait 50 ms, woken 350 ms after t0: 300 ms stopped, so the
  // deadline moves from t0 + 250 to t0 + 550 ms.
  SlotDeadline deadline(t0, milliseconds(250));
  ASSERT_FALSE(deadline.Passed(t0));
  deadline.NextWait(t0, milliseconds(50));
  ASSERT_FALSE(deadline.Passed(t0 + milliseconds(350)));
  for (int ms = 350; ms < 550; ms += 50) {
    ASSERT_FALSE(deadline.Passed(t0 + milliseconds(ms))) << ms;
    deadline.NextWait(t0 + milliseconds(ms), milliseconds(50));
  }
  EXPECT_TRUE(deadline.Passed(t0 + milliseconds(550)));
}

TEST(SlotDeadlineTest, AStopBeforeTheFirstLookCountsNeither) {
  // Stopped 400 ms between the deadline's start and the loop's first turn.
  SlotDeadline deadline(t0, milliseconds(250));
  ASSERT_FALSE(deadline.Passed(t0 + milliseconds(400)));
  EXPECT_EQ(deadline.NextWait(t0 + milliseconds(400), milliseconds(500)), milliseconds(250));
}

TEST(SlotDeadlineTest, LatenessWithinTheToleranceCounts) {
  // Woken 90 ms late (a busy CPU, not a stop): the deadline stays at t0 + 250.
  SlotDeadline deadline(t0, milliseconds(250));
  ASSERT_FALSE(deadline.Passed(t0));
  deadline.NextWait(t0, milliseconds(50));
  ASSERT_FALSE(deadline.Passed(t0 + milliseconds(140)));
  deadline.NextWait(t0 + milliseconds(140), milliseconds(50));
  ASSERT_FALSE(deadline.Passed(t0 + milliseconds(190)));
  deadline.NextWait(t0 + milliseconds(190), milliseconds(50));
  EXPECT_TRUE(deadline.Passed(t0 + milliseconds(250)));
}

}  // namespace
}  // namespace tag::envsim
