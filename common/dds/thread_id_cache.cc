// syscall() with SYS_gettid answered from a per-thread cache (why: the header).
//
// This function is every system call of the process that goes through
// syscall(), Fast DDS's futex waits included, so it takes no lock, waits for
// nothing and initialises nothing lazily: libc's syscall() is found once by
// a constructor at load, before main and before any thread can call.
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

// The answers counted per thread, each thread on a cache line of its own
// (a shared counter would bounce one line between every DDS thread).  A
// thread takes a slot at its first answer; past kCountSlots threads, slots
// are shared, which keeps the total right at a little contention.
constexpr unsigned kCountSlots = 256;
struct alignas(64) CountSlot {
  std::atomic<uint64_t> answers{0};
};
CountSlot count_slots[kCountSlots];
std::atomic<unsigned> next_count_slot{0};
thread_local CountSlot* my_count_slot = nullptr;

void CountAnswer() {
  if (my_count_slot == nullptr)
    my_count_slot = &count_slots[next_count_slot.fetch_add(1, std::memory_order_relaxed) % kCountSlots];
  my_count_slot->answers.fetch_add(1, std::memory_order_relaxed);
}

// A forked child's one thread has an id of its own; the fork copied the
// parent thread's cached one.
void ForgetThreadIdInChild() { cached_thread_id = 0; }

// libc's syscall(), or null where there is none to find (a static link, in
// which this definition is the only one).  Written once, at load.
std::atomic<SyscallFn> libc_syscall{nullptr};

__attribute__((constructor(101))) void FindLibcSyscall() {
  libc_syscall.store(reinterpret_cast<SyscallFn>(dlsym(RTLD_NEXT, "syscall")), std::memory_order_release);
  pthread_atfork(nullptr, nullptr, ForgetThreadIdInChild);
}

}  // namespace

namespace tag::dds::internal {

// The system call itself, as libc's syscall() makes it: the kernel's
// negative error code becomes -1 and errno.
long RawSyscall(long number, long a0, long a1, long a2, long a3, long a4,  // NOLINT(runtime/int)
                long a5) {                                                 // NOLINT(runtime/int)
#if defined(__x86_64__)
  register long r10 __asm__("r10") = a3;  // NOLINT(runtime/int)
  register long r8 __asm__("r8") = a4;    // NOLINT(runtime/int)
  register long r9 __asm__("r9") = a5;    // NOLINT(runtime/int)
  long result;                            // NOLINT(runtime/int)
  __asm__ volatile("syscall"
                   : "=a"(result)
                   : "a"(number), "D"(a0), "S"(a1), "d"(a2), "r"(r10), "r"(r8), "r"(r9)
                   : "rcx", "r11", "memory");
#elif defined(__aarch64__)
  register long x8 __asm__("x8") = number;  // NOLINT(runtime/int)
  register long x0 __asm__("x0") = a0;      // NOLINT(runtime/int)
  register long x1 __asm__("x1") = a1;      // NOLINT(runtime/int)
  register long x2 __asm__("x2") = a2;      // NOLINT(runtime/int)
  register long x3 __asm__("x3") = a3;      // NOLINT(runtime/int)
  register long x4 __asm__("x4") = a4;      // NOLINT(runtime/int)
  register long x5 __asm__("x5") = a5;      // NOLINT(runtime/int)
  __asm__ volatile("svc #0" : "+r"(x0) : "r"(x8), "r"(x1), "r"(x2), "r"(x3), "r"(x4), "r"(x5) : "memory");
  long result = x0;  // NOLINT(runtime/int)
#else
#error "thread_id_cache.cc: no raw system call for this architecture; leave the cache out of this build"
#endif
  if (result < 0 && result > -4096) {
    errno = static_cast<int>(-result);
    return -1;
  }
  return result;
}

}  // namespace tag::dds::internal

// libc's syscall() reads the number and six integer arguments whatever the
// call (a system call has at most six); this one passes them on the same way.
extern "C" long syscall(long number, ...) noexcept {  // NOLINT(runtime/int)
  if (number == SYS_gettid) {
    if (cached_thread_id == 0) cached_thread_id = gettid();  // glibc's wrapper: no syscall()
    CountAnswer();
    return cached_thread_id;
  }
  va_list args;
  va_start(args, number);
  long a[6];  // NOLINT(runtime/int)
  for (long& x : a) x = va_arg(args, long);  // NOLINT(runtime/int)
  va_end(args);
  // Called before the constructor ran (from another library's constructor),
  // or in a static link: the call is made here, as libc would make it.
  const SyscallFn libc = libc_syscall.load(std::memory_order_acquire);
  if (libc == nullptr) return tag::dds::internal::RawSyscall(number, a[0], a[1], a[2], a[3], a[4], a[5]);
  return libc(number, a[0], a[1], a[2], a[3], a[4], a[5]);
}

namespace tag::dds {

bool ThreadIdCacheInstalled() {
  return dlsym(RTLD_DEFAULT, "syscall") == reinterpret_cast<void*>(&::syscall);
}

uint64_t ThreadIdCacheHits() {
  uint64_t total = 0;
  for (const CountSlot& slot : count_slots) total += slot.answers.load(std::memory_order_relaxed);
  return total;
}

bool ThreadIdCacheFoundLibc() { return libc_syscall.load(std::memory_order_acquire) != nullptr; }

}  // namespace tag::dds
