#include "server/worker_pool.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <utility>

namespace mocap::server {

WorkerPool::WorkerPool(int thread_count) {
  if (thread_count <= 0) thread_count = static_cast<int>(std::thread::hardware_concurrency());
  if (thread_count <= 0) thread_count = 1;
  threads_.reserve(2 * static_cast<size_t>(thread_count));
  for (int i = 0; i < thread_count; ++i) {
    threads_.emplace_back([this] { WorkLoop(Priority::kNormal); });
    threads_.emplace_back([this] { WorkLoop(Priority::kLow); });
  }
}

WorkerPool::~WorkerPool() { Stop(); }

bool WorkerPool::Submit(std::function<void()> task, Priority priority) {
  absl::MutexLock lock(&mutex_);
  // Idle and stopping: the threads are leaving (or gone), nobody would run it.
  if (stopping_ && tasks_.empty() && low_tasks_.empty() && running_ == 0) return false;
  (priority == Priority::kNormal ? tasks_ : low_tasks_).push_back(std::move(task));
  return true;
}

void WorkerPool::Stop() {
  {
    absl::MutexLock lock(&mutex_);
    stopping_ = true;
  }
  for (std::thread& thread : threads_) {
    if (thread.joinable()) thread.join();
  }
}

int WorkerPool::queued() const {
  absl::MutexLock lock(&mutex_);
  return static_cast<int>(tasks_.size() + low_tasks_.size());
}

void WorkerPool::WorkLoop(Priority priority) {
  if (priority == Priority::kLow) {
    // Linux: the nice value of this thread only. A failure leaves it at the
    // process's; the queue order still holds.
    setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), kLowPriorityNice);
  }
  std::deque<std::function<void()>>& queue = priority == Priority::kNormal ? tasks_ : low_tasks_;
  while (true) {
    std::function<void()> task;
    {
      absl::MutexLock lock(&mutex_);
      // Every thread leaves only once both queues are empty and nothing
      // runs: a running task may still submit to either queue.
      auto ready = [this, &queue]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
        return !queue.empty() ||
               (stopping_ && running_ == 0 && tasks_.empty() && low_tasks_.empty());
      };
      mutex_.Await(absl::Condition(&ready));
      if (queue.empty()) return;  // stopping, idle: every thread leaves
      task = std::move(queue.front());
      queue.pop_front();
      ++running_;
    }
    task();
    absl::MutexLock lock(&mutex_);
    --running_;
  }
}

}  // namespace mocap::server
