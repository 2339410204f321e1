// A library whose constructor takes its time: while it runs, the thread that
// dlopen()ed it holds the dynamic loader's lock, which dlsym() needs too.
// It runs until the executable releases it (10 s at most).
#include <atomic>
#include <chrono>
#include <thread>

// The executable's (ENABLE_EXPORTS): the state it reads, the release it gives.
extern "C" std::atomic<int> slow_ctor_state;
extern "C" std::atomic<bool> slow_ctor_release;

namespace {
__attribute__((constructor)) void TakeTime() {
  slow_ctor_state.store(1);
  // Until the executable's threads are done, or 10 s at most.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!slow_ctor_release.load() && std::chrono::steady_clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  slow_ctor_state.store(2);
}
}  // namespace
