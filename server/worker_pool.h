// WorkerPool: a fixed set of threads that run submitted tasks in FIFO order.
//
// The server's sessions run on it: a gRPC reaction only queues a session's
// next step (SessionStream schedules itself at most once at a time), so the
// filters and the optimiser never run on gRPC's threads. Tasks must not
// block waiting for other tasks.
//
//   WorkerPool pool(/*thread_count=*/0);   // 0: one thread per core
//   pool.Submit([] { /* one session step */ });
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
  // Not copyable or movable: the threads point at it.
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // thread_count <= 0: std::thread::hardware_concurrency() (at least 1).
  explicit WorkerPool(int thread_count);
  // Stop().
  ~WorkerPool();

  // Queues a task. Returns false (and drops it) only once Stop has begun and
  // the pool is idle: while Stop drains the queue, running tasks may still
  // submit follow-up tasks and those run too.
  bool Submit(std::function<void()> task);

  // Runs every queued task (and what they submit), then joins the threads.
  // Idempotent; must not be called from a task.
  void Stop();

  int thread_count() const { return static_cast<int>(threads_.size()); }
  // Tasks queued and not yet started.
  int queued() const;

 private:
  void WorkLoop();

  mutable absl::Mutex mutex_;
  std::deque<std::function<void()>> tasks_ ABSL_GUARDED_BY(mutex_);
  bool stopping_ ABSL_GUARDED_BY(mutex_) = false;
  int running_ ABSL_GUARDED_BY(mutex_) = 0;  // tasks being run right now
  std::vector<std::thread> threads_;
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_WORKER_POOL_H_
