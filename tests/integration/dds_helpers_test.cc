// tag::dds on a real Fast DDS participant (loopback profile, one process:
// Fast DDS delivers to a reader of the same participant in process): the
// handler mode and TakeAtLeast, on which the actor and envsim round trip rely.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/dds/dds.h"

namespace tag::dds {
namespace {

using Clock = std::chrono::steady_clock;
const std::string kProfile = std::string(TAG_SOURCE_DIR) + "/deploy/qos/local.xml";

// "m" + std::to_string(i), appended: GCC 12 warns (-Wrestrict, a known false
// positive) on operator+(const char*, std::string&&) at -O3.
std::string Numbered(const char* prefix, int i) {
  std::string s = prefix;
  s += std::to_string(i);
  return s;
}

class DdsHelpersTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(dds_.Init(static_cast<int>(getpid() % 200) + 20, kProfile, "tag-test-helpers").ok());
  }
  // A topic of this test alone, whatever else runs on the domain.
  std::string Topic(const std::string& what) {
    return "tag/test/" + what + "/" + std::to_string(getpid());
  }
  static void WaitMatched(const EnvelopeWriter& w, const EnvelopeReader& r) {
    const auto until = Clock::now() + std::chrono::seconds(10);
    while ((w.Matched() < 1 || r.Matched() < 1) && Clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ASSERT_GE(w.Matched(), 1);
  }
  DdsContext dds_;
};

TEST_F(DdsHelpersTest, HandlerGetsEverySampleInOrderAndNothingIsQueued) {
  std::mutex mu;
  std::vector<std::string> got;
  auto w = dds_.Writer(Topic("handler"), QosKind::kStream);
  auto r = dds_.Reader(Topic("handler"), QosKind::kStream,
                       [&](EnvelopeReader& reader, Sample s) {
                         EXPECT_EQ(reader.topic(), Topic("handler"));
                         std::lock_guard<std::mutex> lk(mu);
                         got.push_back(s.payload);
                       });
  ASSERT_TRUE(w && r);
  WaitMatched(*w, *r);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(w->WriteRaw(7, kSchemaVersion, Numbered("m", i)));
  const auto until = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < until) {
    {
      std::lock_guard<std::mutex> lk(mu);
      if (got.size() >= 20) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::lock_guard<std::mutex> lk(mu);
  ASSERT_EQ(got.size(), 20u);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(got[i], Numbered("m", i));
  EXPECT_FALSE(r->Take(std::chrono::milliseconds(0)));  // handed over, not queued
}

TEST_F(DdsHelpersTest, TakeAtLeastReturnsAllQueuedOnceEnoughArrived) {
  auto w = dds_.Writer(Topic("batch"), QosKind::kStream);
  auto r = dds_.Reader(Topic("batch"), QosKind::kStream);
  ASSERT_TRUE(w && r);
  WaitMatched(*w, *r);
  std::thread writer([&] {
    for (int i = 0; i < 4; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      w->WriteRaw(static_cast<uint32_t>(i), kSchemaVersion, Numbered("a", i));
    }
  });
  const auto t0 = Clock::now();
  std::vector<Sample> batch = r->TakeAtLeast(4, std::chrono::seconds(10));
  const auto waited = Clock::now() - t0;
  writer.join();
  ASSERT_EQ(batch.size(), 4u);  // not woken by the first three
  for (int i = 0; i < 4; ++i) EXPECT_EQ(batch[i].key, static_cast<uint32_t>(i));
  EXPECT_GE(waited, std::chrono::milliseconds(60));
  // Fewer than asked for: what there is, at the timeout.
  w->WriteRaw(9, kSchemaVersion, "late");
  batch = r->TakeAtLeast(3, std::chrono::milliseconds(300));
  ASSERT_EQ(batch.size(), 1u);
  EXPECT_EQ(batch[0].payload, "late");
  EXPECT_TRUE(r->TakeAtLeast(1, std::chrono::milliseconds(50)).empty());
}

TEST_F(DdsHelpersTest, TryTakeGivesWhatIsQueuedInOrderAndNothingElse) {
  auto w = dds_.Writer(Topic("try"), QosKind::kStream);
  auto r = dds_.Reader(Topic("try"), QosKind::kStream);
  ASSERT_TRUE(w && r);
  WaitMatched(*w, *r);
  EXPECT_FALSE(r->TryTake());  // nothing written yet
  ASSERT_TRUE(w->WriteRaw(3, kSchemaVersion, "third"));
  ASSERT_TRUE(w->WriteRaw(4, kSchemaVersion, "fourth"));
  const auto until = Clock::now() + std::chrono::seconds(10);
  std::vector<std::string> got;
  while (got.size() < 2 && Clock::now() < until) {
    if (std::optional<Sample> s = r->TryTake()) got.push_back(s->payload);
    else std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(got, (std::vector<std::string>{"third", "fourth"}));
  EXPECT_FALSE(r->TryTake());  // taken once each
}

TEST_F(DdsHelpersTest, LatchedTopicsHearTheStrongestLiveWriterOfAKeyOnly) {
  // Two learners' writers (two participants) on one key: while the
  // stronger lives, the weaker's samples are not delivered; once it is
  // gone, the weaker's next sample is (the same reader, the positive
  // control).  A standby learner that took over, or one stopped and
  // continued, relies on it.
  const int domain = static_cast<int>(getpid() % 200) + 20;
  auto weak_ctx = std::make_unique<DdsContext>();
  auto strong_ctx = std::make_unique<DdsContext>();
  ASSERT_TRUE(weak_ctx->Init(domain, kProfile, "tag-test-weak").ok());
  ASSERT_TRUE(strong_ctx->Init(domain, kProfile, "tag-test-strong").ok());
  auto weak = weak_ctx->Writer(Topic("owned"), QosKind::kLatched, 1);
  auto strong = strong_ctx->Writer(Topic("owned"), QosKind::kLatched, 2);
  auto r = dds_.Reader(Topic("owned"), QosKind::kLatched);
  ASSERT_TRUE(weak && strong && r);
  WaitMatched(*weak, *r);
  WaitMatched(*strong, *r);
  ASSERT_TRUE(strong->WriteRaw(0, kSchemaVersion, "strong 1"));
  std::optional<Sample> s = r->Take(std::chrono::seconds(10));
  ASSERT_TRUE(s);
  EXPECT_EQ(s->payload, "strong 1");
  ASSERT_TRUE(weak->WriteRaw(0, kSchemaVersion, "weak 1"));
  ASSERT_TRUE(weak->WriteRaw(0, kSchemaVersion, "weak 2"));
  EXPECT_FALSE(r->Take(std::chrono::milliseconds(500))) << "the weaker writer was heard";
  strong.reset();
  strong_ctx.reset();  // the stronger learner leaves
  const auto until = Clock::now() + std::chrono::seconds(10);
  while (r->Matched() > 1 && Clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(r->Matched(), 1);
  ASSERT_TRUE(weak->WriteRaw(0, kSchemaVersion, "weak 3"));
  s = r->Take(std::chrono::seconds(10));
  ASSERT_TRUE(s);
  EXPECT_EQ(s->payload, "weak 3");
  EXPECT_FALSE(r->Take(std::chrono::milliseconds(200)));
}

// The freeze watch: the limit from the profile (deploy/qos/local.xml: lease
// 1 s, announcements every 0.1 s: 0.9 s), nothing while the process runs
// (the control), one call once the whole process was SIGSTOPped 1.2 s by a
// child of its own.
TEST_F(DdsHelpersTest, AFreezeLongerThanTheLeaseLessAnAnnouncementIsSeenOnce) {
  EXPECT_EQ(dds_.freeze_limit(), std::chrono::milliseconds(900));
  std::atomic<int> calls{0};
  dds_.WatchForFreezes([&calls] { ++calls; });
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  EXPECT_EQ(calls.load(), 0);
  EXPECT_FALSE(dds_.frozen());
  const pid_t self = getpid();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {  // async-signal-safe calls only
    kill(self, SIGSTOP);
    usleep(1200 * 1000);
    kill(self, SIGCONT);
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);  // returns once this process runs again
  const auto until = Clock::now() + std::chrono::seconds(2);
  while (calls.load() == 0 && Clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // a second call would come now
  EXPECT_EQ(calls.load(), 1);
  EXPECT_TRUE(dds_.frozen());
}

}  // namespace
}  // namespace tag::dds
