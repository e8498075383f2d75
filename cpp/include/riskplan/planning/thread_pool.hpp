// A small fixed pool of worker threads for AO-RRT's batched iterations
// (aorrt.hpp): parallelFor(n, fn) calls fn(i, worker) for every i in [0, n),
// spread over the calling thread (worker 0) and size() - 1 workers, and
// returns when all are done. Portable C++17 (std::thread), no global state;
// with one thread it runs inline. Idle workers spin briefly before they sleep,
// since AO-RRT posts a job every few hundred microseconds. The first exception a call throws is
// rethrown in the caller, the indices not yet started are skipped.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace riskplan::planning {

class ThreadPool {
 public:
  /// `threads` >= 1 in all, the calling thread included.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  void parallelFor(int n, const std::function<void(int index, int worker)>& fn);

 private:
  struct Job;
  void work(int worker);
  void drain(Job& job, int worker);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::shared_ptr<Job> current_;            // the job the workers join (guarded by mutex_)
  std::atomic<unsigned long> posted_{0};    // bumped (under mutex_) for every job and at the end
  bool stop_ = false;                       // guarded by mutex_
};

/// The number of hardware threads, at least 1 (std::thread::hardware_concurrency may say 0).
int hardwareThreads();

}  // namespace riskplan::planning
