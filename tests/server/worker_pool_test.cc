#include "server/worker_pool.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "gtest/gtest.h"

namespace mocap::server {
namespace {

TEST(WorkerPool, RunsEveryTaskBeforeStopReturns) {
  WorkerPool pool(3);
  std::atomic<int> done{0};
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(pool.Submit([&done] { ++done; }));
  pool.Stop();
  EXPECT_EQ(done.load(), 1000);
}

TEST(WorkerPool, ZeroThreadsMeansOnePerCore) {
  WorkerPool pool(0);
  const int cores = static_cast<int>(std::thread::hardware_concurrency());
  EXPECT_EQ(pool.thread_count(), cores > 0 ? cores : 1);
}

TEST(WorkerPool, RunsTasksInParallel) {
  // Two tasks that each wait for the other can only both finish if two
  // threads run them at once.
  WorkerPool pool(2);
  absl::Notification first_started, second_started;
  std::atomic<int> finished{0};
  pool.Submit([&] {
    first_started.Notify();
    second_started.WaitForNotification();
    ++finished;
  });
  pool.Submit([&] {
    second_started.Notify();
    first_started.WaitForNotification();
    ++finished;
  });
  pool.Stop();
  EXPECT_EQ(finished.load(), 2);
}

TEST(WorkerPool, OneThreadRunsTasksInSubmissionOrder) {
  WorkerPool pool(1);
  absl::Mutex mutex;
  std::vector<int> order;
  for (int i = 0; i < 50; ++i) {
    pool.Submit([&, i] {
      absl::MutexLock lock(&mutex);
      order.push_back(i);
    });
  }
  pool.Stop();
  ASSERT_EQ(order.size(), 50u);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(order[i], i);
}

TEST(WorkerPool, TasksSubmittedByTasksDuringStopStillRun) {
  WorkerPool pool(2);
  std::atomic<int> done{0};
  // A chain of 20 tasks, each submitting the next (as a session yields).
  std::function<void(int)> step = [&](int remaining) {
    ++done;
    if (remaining > 0) {
      EXPECT_TRUE(pool.Submit([&, remaining] { step(remaining - 1); }));
    }
  };
  pool.Submit([&] { step(19); });
  pool.Stop();
  EXPECT_EQ(done.load(), 20);
}

int ThisThreadsNice() { return getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid))); }

// A session over its frame-rate bound is queued kLow: its steps run on
// threads of their own at nice 19, so a kNormal task runs while every kLow
// thread is busy (here: blocked until the kNormal task has run, which with
// one queue and one thread could never happen).
TEST(WorkerPool, LowPriorityTasksRunOnTheirOwnThreadsAtTheLowestNice) {
  const int process_nice = ThisThreadsNice();
  WorkerPool pool(1);
  absl::Notification normal_ran;
  std::atomic<int> low_nice{-100}, normal_nice{-100};
  ASSERT_TRUE(pool.Submit(
      [&] {
        low_nice = ThisThreadsNice();
        normal_ran.WaitForNotification();
      },
      WorkerPool::Priority::kLow));
  ASSERT_TRUE(pool.Submit([&] {
    normal_nice = ThisThreadsNice();
    normal_ran.Notify();
  }));
  pool.Stop();
  EXPECT_TRUE(normal_ran.HasBeenNotified());
  EXPECT_EQ(normal_nice.load(), process_nice);
  EXPECT_EQ(low_nice.load(), WorkerPool::kLowPriorityNice);
}

TEST(WorkerPool, OneLowThreadRunsLowTasksInSubmissionOrderAndStopRunsWhatTheySubmit) {
  WorkerPool pool(1);
  absl::Mutex mutex;
  std::vector<int> order;
  std::atomic<int> follow_ups{0};
  for (int i = 0; i < 20; ++i) {
    pool.Submit(
        [&, i] {
          {
            absl::MutexLock lock(&mutex);
            order.push_back(i);
          }
          // A session whose next frame is within its bound again moves back.
          EXPECT_TRUE(pool.Submit([&] { ++follow_ups; }));
        },
        WorkerPool::Priority::kLow);
  }
  pool.Stop();
  ASSERT_EQ(order.size(), 20u);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(order[i], i);
  EXPECT_EQ(follow_ups.load(), 20);
}

TEST(WorkerPool, RefusesTasksAfterStop) {
  WorkerPool pool(1);
  pool.Stop();
  EXPECT_FALSE(pool.Submit([] {}));
  pool.Stop();  // idempotent
}

}  // namespace
}  // namespace mocap::server
