// A fresh process whose threads all make their first system calls at once,
// while another thread is inside dlopen() (holding the dynamic loader's lock
// while a library's constructor runs, until this process releases it or
// 10 s pass).  A syscall() that
// looked libc's up lazily would wait there in dlsym(), and the threads
// meeting its initialisation guard would wait with syscall(SYS_futex), the
// same syscall(), recursing for as long.  Run by thread_id_cache_test with
// the library's path; prints whether every thread finished while the
// constructor still ran, and how many answers the cache gave.
#include <dlfcn.h>
#include <linux/futex.h>
#include <pthread.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "common/dds/thread_id_cache.h"

extern "C" std::atomic<int> slow_ctor_state;
extern "C" std::atomic<bool> slow_ctor_release;
std::atomic<int> slow_ctor_state{0};  // 1 while the library's constructor runs, 2 after
std::atomic<bool> slow_ctor_release{false};

namespace {

std::atomic<bool> go{false};
std::atomic<int> finished{0};
int futex_word = 0;

void* FirstCalls(void*) {
  while (!go.load(std::memory_order_acquire)) {
  }
  // The first call through syscall(): a futex wake that wakes no one.
  if (syscall(SYS_futex, &futex_word, FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0) != 0) std::_Exit(3);
  if (syscall(SYS_gettid) != gettid()) std::_Exit(5);
  finished.fetch_add(1);
  return nullptr;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s THREADS SLOW_CTOR_LIBRARY\n", argv[0]);
    return 64;
  }
  const int threads = std::atoi(argv[1]);
  std::thread loader([library = argv[2]] {
    if (dlopen(library, RTLD_NOW) == nullptr) std::_Exit(7);
  });
  while (slow_ctor_state.load() == 0) {
  }
  std::vector<pthread_t> pool(threads);
  for (auto& t : pool)
    if (pthread_create(&t, nullptr, FirstCalls, nullptr) != 0) return 6;
  go.store(true, std::memory_order_release);
  for (auto& t : pool) pthread_join(t, nullptr);
  const bool during_ctor = slow_ctor_state.load() == 1;
  slow_ctor_release.store(true);
  loader.join();
  std::printf("finished %d during the constructor %s answers %llu\n", finished.load(),
              during_ctor ? "yes" : "no",
              static_cast<unsigned long long>(tag::dds::ThreadIdCacheHits()));  // NOLINT(runtime/int)
  return finished.load() == threads ? 0 : 2;
}
