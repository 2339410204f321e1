// syscall() with SYS_gettid answered from a per-thread cache (why: the header).
#include "common/dds/thread_id_cache.h"

#include <dlfcn.h>
#include <pthread.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdarg>

namespace {

using SyscallFn = long (*)(long, ...);  // NOLINT(runtime/int): libc's signature

thread_local pid_t cached_thread_id = 0;
std::atomic<uint64_t> cache_hits{0};

// A forked child's one thread has an id of its own; the fork copied the
// parent thread's cached one.
void ForgetThreadIdInChild() { cached_thread_id = 0; }
[[maybe_unused]] const int kAtForkRegistered = pthread_atfork(nullptr, nullptr, ForgetThreadIdInChild);

SyscallFn LibcSyscall() {
  static const SyscallFn libc = reinterpret_cast<SyscallFn>(dlsym(RTLD_NEXT, "syscall"));
  return libc;
}

}  // namespace

// libc's syscall() takes the number and six integer arguments whatever the
// call (a system call has at most six); this one passes them on the same way.
extern "C" long syscall(long number, ...) noexcept {  // NOLINT(runtime/int)
  if (number == SYS_gettid) {
    if (cached_thread_id == 0) cached_thread_id = gettid();  // glibc's wrapper: no syscall()
    cache_hits.fetch_add(1, std::memory_order_relaxed);
    return cached_thread_id;
  }
  const SyscallFn libc = LibcSyscall();
  if (libc == nullptr) {
    errno = ENOSYS;
    return -1;
  }
  va_list args;
  va_start(args, number);
  long a[6];  // NOLINT(runtime/int)
  for (long& x : a) x = va_arg(args, long);  // NOLINT(runtime/int)
  va_end(args);
  return libc(number, a[0], a[1], a[2], a[3], a[4], a[5]);
}

namespace tag::dds {

bool ThreadIdCacheInstalled() {
  return dlsym(RTLD_DEFAULT, "syscall") == reinterpret_cast<void*>(&::syscall);
}

uint64_t ThreadIdCacheHits() { return cache_hits.load(std::memory_order_relaxed); }

}  // namespace tag::dds
