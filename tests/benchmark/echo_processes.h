// What the DDS round-trip benchmarks share: the echo processes they start
// (this binary run again with other arguments), their CPU time read while
// they run, and the round trip's counters.
#ifndef TESTS_BENCHMARK_ECHO_PROCESSES_H_
#define TESTS_BENCHMARK_ECHO_PROCESSES_H_

#include <benchmark/benchmark.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/quantile.h"

extern char** environ;

namespace tag::bench {

// SIGTERM to each, then waits for each.
inline void StopAll(const std::vector<pid_t>& pids) {
  for (pid_t p : pids) kill(p, SIGTERM);
  for (pid_t p : pids) waitpid(p, nullptr, 0);
}

// Starts this binary once per argument list (its argv[1..]); on a failure
// stops those started and returns false, with the reason in `error`.
inline bool SpawnSelf(const std::vector<std::vector<std::string>>& arg_lists,
                      std::vector<pid_t>* pids, std::string* error) {
  char self[4096] = {0};
  if (readlink("/proc/self/exe", self, sizeof(self) - 1) < 0) {
    *error = "cannot find /proc/self/exe";
    return false;
  }
  for (const auto& list : arg_lists) {
    std::vector<std::string> args = {self};
    args.insert(args.end(), list.begin(), list.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_t pid = 0;
    if (posix_spawn(&pid, self, nullptr, nullptr, argv.data(), environ) != 0) {
      *error = "cannot start an echo process";
      StopAll(*pids);
      pids->clear();
      return false;
    }
    pids->push_back(pid);
  }
  return true;
}

// CPU seconds (user + system) this process has used, all its threads.
inline double SelfCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// CPU seconds a running child has used, from /proc/<pid>/stat (utime and
// stime, fields 14 and 15, in clock ticks); 0 if it cannot be read.
// (getrusage(RUSAGE_CHILDREN) counts a child only once it is waited for.)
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

// p50_us, p90_us, p99_us of the round trips and cpu_us, the CPU a round.
inline void SetRoundTripCounters(benchmark::State& state, const std::vector<double>& rtt_us,
                                 double cpu_s) {
  if (rtt_us.empty()) return;
  state.counters["p50_us"] = tag::Quantile(rtt_us, 0.5);
  state.counters["p90_us"] = tag::Quantile(rtt_us, 0.9);
  state.counters["p99_us"] = tag::Quantile(rtt_us, 0.99);
  state.counters["cpu_us"] = 1e6 * cpu_s / static_cast<double>(rtt_us.size());
}

// The benchmark's own main after its echo-process dispatch: Google
// Benchmark's flags, then --profile FILE (the Fast DDS profile, into
// `profile`); a domain of its own in *domain, as the tests use. 2 on an
// unknown argument.
inline int RunBenchmarks(const char* name, int argc, char** argv, std::string* profile,
                         int* domain) {
  benchmark::Initialize(&argc, argv);
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--profile") == 0 && i + 1 < argc) {
      *profile = argv[++i];
    } else {
      std::fprintf(stderr, "%s: unknown argument '%s'\n", name, argv[i]);
      return 2;
    }
  }
  *domain = 150 + getpid() % 80;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

}  // namespace tag::bench

#endif  // TESTS_BENCHMARK_ECHO_PROCESSES_H_
