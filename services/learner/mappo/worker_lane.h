// WorkerLane: one extra thread that runs a job while the caller does
// something else, for MAPPO's update, whose critic epochs share nothing with
// the actor's (each has its own loss, gradients and optimiser) and can go on
// while the next rollout runs.  Each job is single-threaded, so the results
// are the same bit for bit with the lane or without.
#ifndef SERVICES_LEARNER_MAPPO_WORKER_LANE_H_
#define SERVICES_LEARNER_MAPPO_WORKER_LANE_H_

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>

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

  // Starts `job` on the lane and returns; `job` must outlive the Wait.
  void Start(const std::function<void()>* job) {
    {
      std::lock_guard<std::mutex> lk(mu_);
      job_ = job;
      done_ = false;
      error_ = nullptr;
    }
    cv_.notify_all();
  }
  // Waits for the job Start gave (at once if none), rethrowing what it threw.
  void Wait() {
    std::unique_lock<std::mutex> lk(mu_);
    cv_.wait(lk, [&] { return done_; });
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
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
