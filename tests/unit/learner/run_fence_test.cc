// One writer per run folder (run/run_fence.h): the latest claim wins, the
// learner it was taken from writes nothing more, and a claim waits for a
// holder that may still be alive, not for one that released the folder or
// whose process is gone.
#include "services/learner/run/run_fence.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "services/learner/run/run_book.h"
#include "services/learner/run/session.h"

namespace tag::learn {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

fs::path FreshDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("tag_fence_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  return d;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

size_t Lines(const fs::path& p) {
  std::ifstream in(p);
  size_t n = 0;
  for (std::string l; std::getline(in, l);) ++n;
  return n;
}

TEST(RunFenceTest, TheLatestClaimHoldsTheFolderAndTheEarlierOneLearnsIt) {
  const fs::path dir = FreshDir("latest");
  RunFence::Claimed first_claim, second_claim;
  StatusOr<RunFence> first = RunFence::Claim(dir.string(), milliseconds(0), &first_claim);
  ASSERT_TRUE(first.ok()) << first.status().message();
  EXPECT_TRUE(first->Check().ok());
  EXPECT_EQ(first_claim.taken_from, "");
  EXPECT_FALSE(first_claim.waited);
  EXPECT_EQ(Slurp(dir / RunFence::kFileName), "holder " + first->token() + "\nstate held\n");

  // This process is alive and has not released it: the second claim takes
  // it from the first and must wait for it.
  StatusOr<RunFence> second = RunFence::Claim(dir.string(), milliseconds(0), &second_claim);
  ASSERT_TRUE(second.ok()) << second.status().message();
  EXPECT_NE(first->token(), second->token());
  EXPECT_EQ(second_claim.taken_from, first->token());
  EXPECT_TRUE(second_claim.waited);
  EXPECT_TRUE(second->Check().ok());
  const Status lost = first->Check();
  ASSERT_FALSE(lost.ok());
  EXPECT_NE(lost.message().find("holds " + second->token()), std::string::npos) << lost.message();

  // Release by the one that lost it does nothing; by the holder, the next
  // claim takes a released folder and does not wait.
  first->Release();
  EXPECT_EQ(Slurp(dir / RunFence::kFileName), "holder " + second->token() + "\nstate held\n");
  second->Release();
  EXPECT_EQ(Slurp(dir / RunFence::kFileName), "holder " + second->token() + "\nstate released\n");
  RunFence::Claimed third_claim;
  ASSERT_TRUE(RunFence::Claim(dir.string(), milliseconds(0), &third_claim).ok());
  EXPECT_EQ(third_claim.taken_from, "");
  EXPECT_FALSE(third_claim.waited);
  fs::remove_all(dir);
}

TEST(RunFenceTest, AClaimDoesNotWaitForAHolderWhoseProcessIsGone) {
  const fs::path dir = FreshDir("gone");
  // A child claims the folder and exits without releasing it (as a
  // SIGKILLed learner does); reaped, its pid is no process.
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    StatusOr<RunFence> f = RunFence::Claim(dir.string(), milliseconds(0));
    _exit(f.ok() ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  const std::string held = Slurp(dir / RunFence::kFileName);
  ASSERT_NE(held.find("/" + std::to_string(child) + "/"), std::string::npos) << held;
  RunFence::Claimed claimed;
  ASSERT_TRUE(RunFence::Claim(dir.string(), milliseconds(0), &claimed).ok());
  EXPECT_NE(claimed.taken_from, "");
  EXPECT_FALSE(claimed.waited);
  fs::remove_all(dir);
}

// The run folder's bookkeeping writes nothing once another learner claimed
// the folder: no episode row, no train.csv row, no snapshot, no checkpoint.
TEST(RunFenceTest, ARunBookTakenOverWritesNothingMore) {
  const fs::path dir = FreshDir("book");
  SessionOptions opt;
  opt.run_dir = dir.string();
  opt.episodes = 8;
  opt.snapshots = 0;
  RunBook book;
  ASSERT_TRUE(book.Open(opt, "", [](const std::string&) { return std::string(); }, "update,x").ok());
  std::vector<rollout::EpisodeRow> rows(2);
  TrainReport rep;
  std::string saving = "first";
  auto save = [&](const std::string& path, const std::string&) { std::ofstream(path) << saving; };
  // The control: while it holds the folder, each write lands.
  ASSERT_TRUE(book.RecordUpdate(rows, 1, &rep).ok());
  ASSERT_TRUE(book.WriteTrainRow("1,a\n").ok());
  ASSERT_TRUE(book.Checkpoint(save, 3, PolicyWeights{}).ok());
  EXPECT_EQ(Lines(dir / "metrics.csv"), 1u + 2u);
  EXPECT_EQ(Lines(dir / "train.csv"), 1u + 1u);
  EXPECT_TRUE(fs::exists(dir / "checkpoints" / "ckpt-2.pt"));

  StatusOr<RunFence> standby = RunFence::Claim(dir.string(), milliseconds(0));
  ASSERT_TRUE(standby.ok());
  saving = "second";
  EXPECT_FALSE(book.StillHeld().ok());
  EXPECT_FALSE(book.RecordUpdate(rows, 2, &rep).ok());
  EXPECT_FALSE(book.WriteTrainRow("2,b\n").ok());
  EXPECT_FALSE(book.WriteSnapshot(PolicyWeights{}).ok());
  EXPECT_FALSE(book.Checkpoint(save, 3, PolicyWeights{}).ok());
  EXPECT_EQ(Lines(dir / "metrics.csv"), 1u + 2u);
  EXPECT_EQ(Lines(dir / "train.csv"), 1u + 1u);
  EXPECT_EQ(Slurp(dir / "checkpoints" / "ckpt-2.pt"), "first");
  EXPECT_FALSE(fs::exists(dir / "policies"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tag::learn
