// WorkerPool: threads that run submitted tasks, FIFO within each of two
// priorities. kNormal tasks run on thread_count threads of their own; kLow
// tasks on as many threads again, at the lowest scheduling priority the OS
// gives (nice 19), so they get only the CPU that nothing else wants.
//
// The server's sessions run on it: a gRPC reaction only queues a session's
// next step (SessionStream schedules itself at most once at a time), so the
// filters and the optimiser never run on gRPC's threads. A session sending
// faster than its frame-rate bound (frame_rate_bound.h) queues its steps as
// kLow: it is served after the sessions within their rate, by the queue and
// by the OS scheduler (its threads would otherwise share the cores equally
// with gRPC's, which refine the cheap sessions inline). Tasks must not block
// waiting for other tasks.
//
//   WorkerPool pool(/*thread_count=*/0);   // 0: one thread per core (and as many kLow)
//   pool.Submit([] { /* one session step */ });
//   pool.Submit([] { /* a step over its rate */ }, WorkerPool::Priority::kLow);
//   pool.Stop();                           // runs what is queued, joins
#ifndef MOCAP_SERVER_WORKER_POOL_H_
#define MOCAP_SERVER_WORKER_POOL_H_

#include <deque>
#include <functional>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace mocap::server {

class WorkerPool final {
 public:
  enum class Priority { kNormal, kLow };
  // The nice value of the kLow threads (Linux: per thread; raising it needs
  // no privilege).
  static constexpr int kLowPriorityNice = 19;

  // Not copyable or movable: the threads point at it.
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // thread_count <= 0: std::thread::hardware_concurrency() (at least 1);
  // that many kNormal threads and as many kLow ones.
  explicit WorkerPool(int thread_count);
  // Stop().
  ~WorkerPool();

  // Queues a task. Returns false (and drops it) only once Stop has begun and
  // the pool is idle: while Stop drains the queues, running tasks may still
  // submit follow-up tasks (of either priority) and those run too.
  bool Submit(std::function<void()> task, Priority priority = Priority::kNormal);

  // Runs every queued task (and what they submit), then joins the threads.
  // Idempotent; must not be called from a task.
  void Stop();

  // kNormal threads (there are as many kLow ones).
  int thread_count() const { return static_cast<int>(threads_.size() / 2); }
  // Tasks queued and not yet started, both priorities.
  int queued() const;

 private:
  void WorkLoop(Priority priority);

  mutable absl::Mutex mutex_;
  std::deque<std::function<void()>> tasks_ ABSL_GUARDED_BY(mutex_);      // kNormal
  std::deque<std::function<void()>> low_tasks_ ABSL_GUARDED_BY(mutex_);  // kLow
  bool stopping_ ABSL_GUARDED_BY(mutex_) = false;
  int running_ ABSL_GUARDED_BY(mutex_) = 0;  // tasks being run right now
  std::vector<std::thread> threads_;
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_WORKER_POOL_H_
