// WorkerLane: one extra thread that runs a job while the caller runs another,
// for MAPPO's update, whose actor and critic passes share nothing (each has
// its own loss, gradients and optimiser).  Each job is single-threaded, so
// the results are the same bit for bit with one lane or two.
#ifndef SERVICES_LEARNER_MAPPO_WORKER_LANE_H_
#define SERVICES_LEARNER_MAPPO_WORKER_LANE_H_

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace tag::learn {

class WorkerLane {
 public:
  WorkerLane() : thread_([this] { Loop(); }) {}
  ~WorkerLane() {
    {
      std::lock_guard<std::mutex> lk(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  WorkerLane(const WorkerLane&) = delete;
  WorkerLane& operator=(const WorkerLane&) = delete;

  // Runs `there` on the lane and `here` on the caller; returns when both
  // are done, rethrowing what either threw.
  void RunBoth(const std::function<void()>& here, const std::function<void()>& there) {
    {
      std::lock_guard<std::mutex> lk(mu_);
      job_ = &there;
      done_ = false;
      error_ = nullptr;
    }
    cv_.notify_all();
    std::exception_ptr mine;
    try {
      here();
    } catch (...) {
      mine = std::current_exception();
    }
    std::unique_lock<std::mutex> lk(mu_);
    cv_.wait(lk, [&] { return done_; });
    if (mine) std::rethrow_exception(mine);
    if (error_) std::rethrow_exception(error_);
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> lk(mu_);
    for (;;) {
      cv_.wait(lk, [&] { return stop_ || job_ != nullptr; });
      if (stop_) return;
      const std::function<void()>* job = job_;
      job_ = nullptr;
      lk.unlock();
      std::exception_ptr err;
      try {
        (*job)();
      } catch (...) {
        err = std::current_exception();
      }
      lk.lock();
      error_ = err;
      done_ = true;
      cv_.notify_all();
    }
  }

  std::mutex mu_;
  std::condition_variable cv_;
  const std::function<void()>* job_ = nullptr;
  bool done_ = true, stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;  // last: it starts once the rest is initialised
};

}  // namespace tag::learn

#endif  // SERVICES_LEARNER_MAPPO_WORKER_LANE_H_
