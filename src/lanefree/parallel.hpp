// A small pool of worker threads for the per-vehicle stages of the step.
//
// for_each(n, body) calls body(i, worker) once for every i in [0, n), spread
// over the pool's threads (the calling thread is worker 0). Indices are handed
// out in blocks from a shared counter, so which worker takes which index varies
// from run to run: a body must write only to slots of its own index (or to
// scratch of its own worker) for the results to be the same at every thread
// count. Reductions are done afterwards, in index order, by the caller.
//
// std::thread rather than OpenMP: the pool is plain C++20 (mutex, condition
// variable, atomics), so ThreadSanitizer sees every synchronisation without an
// instrumented OpenMP runtime (decisions.md D61). A worker waiting for the next
// job, and the caller waiting for the workers, poll for a while (50 us, yielding
// the core at each poll) before they sleep on the condition variable: a step hands out several jobs a
// millisecond, and a sleep and wake-up per job cost more than the job (D70).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace lanefree {

// the machine's hardware threads (at least 1)
int hardware_threads();

class WorkerPool {
 public:
  // threads <= 1: no worker threads, every call runs on the caller
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  // body(i, worker) for i in [0, n); returns when all are done. An exception
  // thrown by a body is rethrown here (the first one; the others are dropped).
  void for_each(std::size_t n, const std::function<void(std::size_t, int)>& body);

 private:
  void work(int worker);
  void drain(int worker);

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  // a new job: generation_ moves on (written under mutex_, read by spinning
  // workers without it); busy_ counts the workers still in the current job
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<int> busy_{0};
  bool stop_ = false;             // guarded by mutex_
  // the current job, written under mutex_ before generation_ moves on
  const std::function<void(std::size_t, int)>* body_ = nullptr;
  std::size_t n_ = 0;
  std::size_t block_ = 1;
  std::atomic<std::size_t> next_{0};
  std::exception_ptr error_;  // guarded by mutex_
};

}  // namespace lanefree
