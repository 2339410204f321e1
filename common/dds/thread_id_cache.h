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
#ifndef COMMON_DDS_THREAD_ID_CACHE_H_
#define COMMON_DDS_THREAD_ID_CACHE_H_

#include <cstdint>

namespace tag::dds {

// True when the process's libraries call this file's syscall(), not libc's
// (the dynamic linker found the executable's definition first).
bool ThreadIdCacheInstalled();

// How many SYS_gettid calls the cache has answered in this process.
uint64_t ThreadIdCacheHits();

}  // namespace tag::dds

#endif  // COMMON_DDS_THREAD_ID_CACHE_H_
