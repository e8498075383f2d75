#include "riskplan/planning/thread_pool.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <stdexcept>
#include <string>

namespace riskplan::planning {
namespace {
// A worker that finished a job spins this long for the next one before it sleeps on the condition variable:
// AO-RRT's batches come every few hundred microseconds, and a wake-up through the kernel costs tens of them.
constexpr auto kSpin = std::chrono::microseconds(500);
}  // namespace

/// One parallelFor call: its own counters, so that a worker that wakes late for an earlier job only sees that
/// job's indices, all taken.
struct ThreadPool::Job {
  const std::function<void(int, int)>* fn = nullptr;
  int n = 0;
  std::atomic<int> next{0};  // the next index to claim
  std::atomic<int> done{0};  // indices finished or skipped
  std::exception_ptr error;  // the first exception (guarded by the pool's mutex)
};

int hardwareThreads() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

ThreadPool::ThreadPool(int threads) {
  if (threads < 1) throw std::invalid_argument("ThreadPool: expected at least 1 thread, got " + std::to_string(threads));
  workers_.reserve(threads - 1);
  for (int w = 1; w < threads; ++w) workers_.emplace_back([this, w] { work(w); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    posted_.fetch_add(1);
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::drain(Job& job, int worker) {
  for (int i = job.next.fetch_add(1); i < job.n; i = job.next.fetch_add(1)) {
    int finished = 1;
    try {
      (*job.fn)(i, worker);
    } catch (...) {
      const int claimed = job.next.exchange(job.n);  // no index after this one starts
      finished += std::max(0, job.n - claimed);      // ... and those are skipped
      std::lock_guard<std::mutex> lock(mutex_);
      if (!job.error) job.error = std::current_exception();
    }
    job.done.fetch_add(finished);
  }
}

void ThreadPool::work(int worker) {
  unsigned long seen = 0;
  for (;;) {
    // spin a little for the next job, then sleep until one is posted
    const auto until = std::chrono::steady_clock::now() + kSpin;
    while (posted_.load() == seen && std::chrono::steady_clock::now() < until) std::this_thread::yield();
    std::shared_ptr<Job> job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || posted_.load() != seen; });
      if (stop_) return;
      seen = posted_.load();
      job = current_;
    }
    if (job) drain(*job, worker);
  }
}

void ThreadPool::parallelFor(int n, const std::function<void(int, int)>& fn) {
  if (n <= 0) return;
  if (workers_.empty() || n == 1) {
    for (int i = 0; i < n; ++i) fn(i, 0);
    return;
  }
  auto job = std::make_shared<Job>();
  job->fn = &fn;
  job->n = n;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    current_ = job;
    posted_.fetch_add(1);
  }
  wake_.notify_all();
  drain(*job, 0);
  while (job->done.load() != job->n) std::this_thread::yield();  // the last indices, a few microseconds
  std::exception_ptr error;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    current_.reset();
    error = job->error;
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace riskplan::planning
