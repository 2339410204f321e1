// common/dds/thread_id_cache: syscall(SYS_gettid) from a per-thread cache,
// every other system call passed on with its arguments, a forked child's id
// its own, and Fast DDS's lock checks answered by it.  The test that starts
// Fast DDS comes last: the counts before it are this file's calls alone.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "common/dds/dds.h"
#include "common/dds/thread_id_cache.h"

namespace tag::dds {
namespace {

using Clock = std::chrono::steady_clock;

TEST(ThreadIdCacheTest, IsTheSyscallTheLibrariesCall) { EXPECT_TRUE(ThreadIdCacheInstalled()); }

TEST(ThreadIdCacheTest, AnswersEachThreadItsOwnId) {
  const uint64_t before = ThreadIdCacheHits();
  std::vector<pid_t> cached(4), real(4);
  std::vector<std::thread> threads;
  for (int i = 0; i < 4; ++i)
    threads.emplace_back([i, &cached, &real] {
      for (int n = 0; n < 3; ++n) cached[i] = static_cast<pid_t>(syscall(SYS_gettid));
      real[i] = gettid();  // glibc's own wrapper: the kernel's answer
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(ThreadIdCacheHits() - before, 12u);  // 4 threads x 3 calls
  EXPECT_EQ(cached, real);
  EXPECT_EQ(std::set<pid_t>(cached.begin(), cached.end()).size(), 4u);
  EXPECT_EQ(syscall(SYS_gettid), gettid());  // the main thread too
}

TEST(ThreadIdCacheTest, PassesOtherCallsOnWithTheirArguments) {
  const uint64_t before = ThreadIdCacheHits();
  EXPECT_EQ(syscall(SYS_getpid), getpid());
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const std::string sent = "six args";
  EXPECT_EQ(syscall(SYS_write, fds[1], sent.data(), sent.size()),
            static_cast<long>(sent.size()));  // NOLINT(runtime/int)
  char got[16] = {};
  EXPECT_EQ(read(fds[0], got, sizeof(got)), static_cast<ssize_t>(sent.size()));
  EXPECT_EQ(std::string(got), sent);
  EXPECT_EQ(syscall(SYS_close, fds[0]), 0);
  EXPECT_EQ(syscall(SYS_close, fds[0]), -1);  // closed: libc's errno convention
  EXPECT_EQ(errno, EBADF);
  close(fds[1]);
  EXPECT_EQ(ThreadIdCacheHits(), before);
}

TEST(ThreadIdCacheTest, FoundLibcsSyscallAtLoad) { EXPECT_TRUE(ThreadIdCacheFoundLibc()); }

// What the cache does in a static link, where there is no libc syscall():
// the call itself, with libc's convention for errors.
TEST(ThreadIdCacheTest, MakesACallItselfAsLibcWould) {
  EXPECT_EQ(internal::RawSyscall(SYS_getpid, 0, 0, 0, 0, 0, 0), getpid());
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const std::string sent = "raw";
  EXPECT_EQ(internal::RawSyscall(SYS_write, fds[1], reinterpret_cast<long>(sent.data()),  // NOLINT
                                 static_cast<long>(sent.size()), 0, 0, 0),                // NOLINT
            3);
  char got[8] = {};
  EXPECT_EQ(read(fds[0], got, sizeof(got)), 3);
  EXPECT_EQ(std::string(got), sent);
  close(fds[0]);
  errno = 0;
  EXPECT_EQ(internal::RawSyscall(SYS_close, fds[0], 0, 0, 0, 0, 0), -1);
  EXPECT_EQ(errno, EBADF);
  close(fds[1]);
}

// Fresh processes whose 128 threads make their first system calls at once,
// futex waits among them, while another thread holds the dynamic loader's
// lock in dlopen(): each must finish, every thread done before the loader
// lets go (no system call waits for it) and every SYS_gettid answered from
// the cache (bounded here at 20 s a run).
TEST(ThreadIdCacheTest, ManyThreadsFirstCallsDuringADlopenFinish) {
  const std::string child = THREAD_ID_CACHE_FIRST_CALLS;
  const std::string library = THREAD_ID_CACHE_SLOW_CTOR;
  const std::string log = ::testing::TempDir() + "first_calls_" + std::to_string(getpid()) + ".log";
  for (int run = 0; run < 10; ++run) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::string threads = "128";
    char* argv[] = {const_cast<char*>(child.c_str()), threads.data(), const_cast<char*>(library.c_str()),
                    nullptr};
    pid_t pid = 0;
    ASSERT_EQ(posix_spawn(&pid, argv[0], &fa, nullptr, argv, environ), 0) << "cannot start " << child;
    posix_spawn_file_actions_destroy(&fa);
    int status = 0;
    const auto until = Clock::now() + std::chrono::seconds(20);
    pid_t done = 0;
    while ((done = waitpid(pid, &status, WNOHANG)) == 0 && Clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (done == 0) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      FAIL() << "run " << run << ": the threads' first calls hung";
    }
    ASSERT_TRUE(WIFEXITED(status)) << "run " << run << ": killed by signal " << WTERMSIG(status);
    ASSERT_EQ(WEXITSTATUS(status), 0) << "run " << run;
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    ASSERT_EQ(text.str(), "finished 128 during the constructor yes answers 128\n") << "run " << run;
  }
  std::remove(log.c_str());
}

TEST(ThreadIdCacheTest, AForkedChildGetsItsOwnId) {
  const pid_t parent_thread = static_cast<pid_t>(syscall(SYS_gettid));  // cached now
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const pid_t mine = static_cast<pid_t>(syscall(SYS_gettid));
    _exit(mine == gettid() && mine != parent_thread ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the child was answered its parent's thread id";
}

TEST(ThreadIdCacheTest, AnswersFastDdsLockChecks) {
  DdsContext dds;
  ASSERT_TRUE(dds.Init(static_cast<int>(getpid() % 200) + 20,
                       std::string(TAG_SOURCE_DIR) + "/deploy/qos/local.xml", "tag-test-tid")
                  .ok());
  const std::string topic = "tag/test/tid/" + std::to_string(getpid());
  auto w = dds.Writer(topic, QosKind::kStream);
  auto r = dds.Reader(topic, QosKind::kStream);
  ASSERT_TRUE(w && r);
  const auto until = Clock::now() + std::chrono::seconds(10);
  while ((w->Matched() < 1 || r->Matched() < 1) && Clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GE(r->Matched(), 1);
  const uint64_t before = ThreadIdCacheHits();
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(w->WriteRaw(1, kSchemaVersion, "x"));
  EXPECT_EQ(r->TakeAtLeast(20, std::chrono::seconds(10)).size(), 20u);
  // Each sample received goes through WriterProxy::change_was_received and
  // received_change_set, each asserting its lock's owner once.
  EXPECT_GE(ThreadIdCacheHits() - before, 40u);
}

}  // namespace
}  // namespace tag::dds
