// The thread id of syscall(SYS_gettid), answered from a per-thread cache.
//
// Debian builds Fast DDS 2.9 with its assert()s on, and its WriterProxy
// checks under every lock that the caller holds the mutex:
// assert(get_mutex_owner() == get_thread_id()), get_thread_id() being
// syscall(SYS_gettid).  That is 9 system calls for every sample an actor
// receives and 28 a slot in envsim (strace -c -f of a training run), and a
// system call costs about 1 µs on these VMs (10-20 times a bare machine's).
// A thread's id never changes, so thread_id_cache.cc defines syscall()
// itself: every shared library of a process that links it (libfastrtps
// included) binds to that definition ahead of libc's, which answers
// SYS_gettid from the cache and passes every other call on to libc.
// It takes no lock and waits for nothing (it is also every futex wait of
// the process), and where libc has no syscall() to find (a static link) it
// makes the calls itself.
#ifndef COMMON_DDS_THREAD_ID_CACHE_H_
#define COMMON_DDS_THREAD_ID_CACHE_H_

#include <cstdint>

namespace tag::dds {

// True when the process's libraries call this file's syscall(), not libc's
// (the dynamic linker found the executable's definition first).
bool ThreadIdCacheInstalled();

// How many SYS_gettid calls the cache has answered in this process, all
// threads together (each thread counts on a cache line of its own).
uint64_t ThreadIdCacheHits();

// True when the constructor at load found libc's syscall() to pass calls
// on to; false in a static link, where the cache makes the calls itself.
bool ThreadIdCacheFoundLibc();

namespace internal {
// A system call made directly, with libc's convention for errors (-1 and
// errno): what the cache does where there is no libc syscall() to call.
long RawSyscall(long number, long a0, long a1, long a2, long a3, long a4, long a5);  // NOLINT(runtime/int)
}  // namespace internal

}  // namespace tag::dds

#endif  // COMMON_DDS_THREAD_ID_CACHE_H_
