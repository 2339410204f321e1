// CPU time of this process and of the child processes a benchmark started,
// read while they run (getrusage(RUSAGE_CHILDREN) counts a child only once
// it is waited for, start-up included).
#ifndef TESTS_BENCHMARK_PROCESS_CPU_H_
#define TESTS_BENCHMARK_PROCESS_CPU_H_

#include <sys/resource.h>
#include <sys/types.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace tag::bench {

// CPU seconds (user + system) this process has used, all its threads.
inline double SelfCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// CPU seconds a running child has used, from /proc/<pid>/stat (utime and
// stime, fields 14 and 15, in clock ticks); 0 if it cannot be read.
inline double ChildCpuSeconds(pid_t pid) {
  FILE* f = std::fopen(("/proc/" + std::to_string(pid) + "/stat").c_str(), "r");
  if (f == nullptr) return 0;
  char buf[1024] = {0};
  const size_t n = std::fread(buf, 1, sizeof(buf) - 1, f);
  std::fclose(f);
  const char* p = std::strrchr(buf, ')');  // the name may hold spaces
  if (n == 0 || p == nullptr) return 0;
  unsigned long utime = 0, stime = 0;
  // After ") ": the state, then fields 4..13, then utime and stime.
  if (std::sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &utime, &stime) !=
      2)
    return 0;
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// This process's CPU seconds and those of `children`.
inline double CpuSeconds(const std::vector<pid_t>& children) {
  double s = SelfCpuSeconds();
  for (pid_t p : children) s += ChildCpuSeconds(p);
  return s;
}

}  // namespace tag::bench

#endif  // TESTS_BENCHMARK_PROCESS_CPU_H_
