// One background thread that runs jobs in order: dttlearn's saves and cascade rebuilds, off the
// streaming thread. Jobs must not throw (they catch and report their own errors).
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

class DttSerialWorker {
 public:
  DttSerialWorker() : thread_([this] { run(); }) {}
  ~DttSerialWorker() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    thread_.join();  // runs the jobs still queued first
  }
  DttSerialWorker(const DttSerialWorker&) = delete;
  DttSerialWorker& operator=(const DttSerialWorker&) = delete;

  void post(std::function<void()> job) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_.push_back(std::move(job));
    }
    wake_.notify_all();
  }
  // Blocks until every job posted so far has run.
  void waitIdle() {
    std::unique_lock<std::mutex> lock(mutex_);
    idle_.wait(lock, [this] { return jobs_.empty() && !busy_; });
  }
  bool busy() {
    std::lock_guard<std::mutex> lock(mutex_);
    return busy_ || !jobs_.empty();
  }

 private:
  void run() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [this] { return quit_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // quit with nothing left
      std::function<void()> job = std::move(jobs_.front());
      jobs_.pop_front();
      busy_ = true;
      lock.unlock();
      job();
      lock.lock();
      busy_ = false;
      if (jobs_.empty()) idle_.notify_all();
    }
  }
  std::mutex mutex_;
  std::condition_variable wake_, idle_;
  std::deque<std::function<void()>> jobs_;
  bool busy_ = false, quit_ = false;
  std::thread thread_;  // last: starts once the rest is built
};
