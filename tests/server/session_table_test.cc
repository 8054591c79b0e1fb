#include "server/session_table.h"

#include <memory>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/session_handler.h"
#include "server/session_stream.h"
#include "server/worker_pool.h"

namespace mocap::server {
namespace {

// Leaves every read in flight and records how the stream finished.
class FinishRecorder final : public StreamTransport {
 public:
  void StartRead(v1::RefineRequest*) override {}
  void StartWrite(const v1::RefineResponse*) override {
    absl::MutexLock lock(&mutex_);
    ++writes_;
  }
  void Finish(const absl::Status& status) override {
    absl::MutexLock lock(&mutex_);
    status_ = status;
  }
  // The status Finish was given, waiting up to 10 s for it (the bound is
  // about liveness, not speed); nullopt if it never came.
  std::optional<absl::Status> AwaitFinish() {
    absl::MutexLock lock(&mutex_);
    auto finished = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) { return status_.has_value(); };
    mutex_.AwaitWithTimeout(absl::Condition(&finished), absl::Seconds(10));
    return status_;
  }
  int writes() {
    absl::MutexLock lock(&mutex_);
    return writes_;
  }

 private:
  absl::Mutex mutex_;
  std::optional<absl::Status> status_ ABSL_GUARDED_BY(mutex_);
  int writes_ ABSL_GUARDED_BY(mutex_) = 0;
};

// A session with no state yet: a drain appends no checkpoint.
class IdleHandler final : public SessionHandler {
 public:
  absl::Status Handle(const v1::RefineRequest&, int64_t, std::vector<v1::RefineResponse>&,
                      FrameOutcome*) override {
    return absl::OkStatus();
  }
  void End(std::vector<v1::RefineResponse>&) override {}
  void AppendCheckpoint(std::vector<v1::RefineResponse>&) override {}
  const v1::SessionSummary& summary() const override { return summary_; }

 private:
  v1::SessionSummary summary_;
};

// A started stream on its own recorder, as a reactor would make it.
struct Call {
  Call(const std::string& id, WorkerPool* pool) {
    SessionStream::Options options;
    options.session_id = id;
    stream = std::make_shared<SessionStream>(options, std::make_unique<IdleHandler>(), &transport,
                                             pool, SessionStreamHooks{});
    stream->Start();
  }
  FinishRecorder transport;  // declared first: the stream points at it
  std::shared_ptr<SessionStream> stream;
};

TEST(SessionTableTest, ReservesNumberedIdsUpToMaxSessions) {
  SessionTable table(/*max_sessions=*/3, "p");
  EXPECT_EQ(table.Reserve().value(), "p-1");
  EXPECT_EQ(table.Reserve().value(), "p-2");
  EXPECT_EQ(table.Reserve().value(), "p-3");
  const absl::StatusOr<std::string> fourth = table.Reserve();
  EXPECT_EQ(fourth.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(fourth.status().message(), testing::HasSubstr("maximum of 3 open sessions"));
  // A freed slot is taken again, with the next number (ids are never reused).
  table.Remove("p-2");
  EXPECT_EQ(table.size(), 2);
  EXPECT_EQ(table.Reserve().value(), "p-4");
  table.Remove("no-such-id");  // ignored
  EXPECT_EQ(table.size(), 3);
}

TEST(SessionTableTest, ConcurrentReservationsStopExactlyAtTheLimit) {
  // 8 threads x 50 attempts = 400 against a limit of 100: exactly 100 get
  // a slot, each a different id, whatever the interleaving.
  constexpr int kThreads = 8, kAttempts = 50, kMax = 100;
  SessionTable table(kMax, "p");
  absl::Mutex mutex;
  std::vector<std::string> ids;
  int refused = 0;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < kAttempts; ++i) {
        absl::StatusOr<std::string> id = table.Reserve();
        absl::MutexLock lock(&mutex);
        if (id.ok()) {
          ids.push_back(*id);
        } else {
          EXPECT_EQ(id.status().code(), absl::StatusCode::kResourceExhausted);
          ++refused;
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(ids.size(), static_cast<size_t>(kMax));
  EXPECT_EQ(refused, kThreads * kAttempts - kMax);
  EXPECT_EQ(std::set<std::string>(ids.begin(), ids.end()).size(), ids.size());
  EXPECT_EQ(table.size(), kMax);

  // Removed from two threads at once, while a third waits for the end.
  std::thread waiter(
      [&table] { EXPECT_TRUE(table.WaitUntilEmpty(absl::Now() + absl::Seconds(10))); });
  std::thread first([&] {
    for (size_t i = 0; i < ids.size(); i += 2) table.Remove(ids[i]);
  });
  std::thread second([&] {
    for (size_t i = 1; i < ids.size(); i += 2) table.Remove(ids[i]);
  });
  first.join();
  second.join();
  waiter.join();
  EXPECT_EQ(table.size(), 0);
}

TEST(SessionTableTest, WaitUntilEmptyIsFalseWhileASlotIsTaken) {
  SessionTable table(4, "p");
  EXPECT_TRUE(table.WaitUntilEmpty(absl::Now()));
  const std::string id = table.Reserve().value();
  EXPECT_FALSE(table.WaitUntilEmpty(absl::Now() + absl::Milliseconds(1)));
  table.Remove(id);
  EXPECT_TRUE(table.WaitUntilEmpty(absl::Now()));
}

TEST(SessionTableTest, HoldsStreamsWeaklyAndKeepsTheSlotUntilRemoved) {
  WorkerPool pool(1);
  SessionTable table(4, "p");
  const std::string id = table.Reserve().value();
  auto call = std::make_unique<Call>(id, &pool);
  table.Attach(id, call->stream);
  ASSERT_EQ(table.Streams().size(), 1u);
  EXPECT_EQ(table.Streams().front(), call->stream);
  // The reactor lets go of its stream before gRPC's OnDone removes the slot.
  call->stream.reset();
  EXPECT_TRUE(table.Streams().empty());
  EXPECT_EQ(table.size(), 1);
  pool.Stop();  // before the calls go: queued runs point at their transports
}

TEST(SessionTableTest, DrainRefusesNewSessionsAndDrainsAttachedOnesAndLateAttaches) {
  WorkerPool pool(2);
  SessionTable table(8, "p");
  const std::string a = table.Reserve().value();
  const std::string b = table.Reserve().value();
  const std::string late = table.Reserve().value();  // its stream is made after the drain
  Call call_a(a, &pool), call_b(b, &pool);
  table.Attach(a, call_a.stream);
  table.Attach(b, call_b.stream);

  EXPECT_EQ(table.StartDrain(), 2);  // the two attached streams
  const absl::StatusOr<std::string> refused = table.Reserve();
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(refused.status().message(), testing::HasSubstr("draining"));

  Call call_late(late, &pool);
  table.Attach(late, call_late.stream);  // drains at once
  for (Call* call : {&call_a, &call_b, &call_late}) {
    const std::optional<absl::Status> status = call->transport.AwaitFinish();
    EXPECT_EQ(status.value_or(absl::OkStatus()).code(), absl::StatusCode::kUnavailable);
    EXPECT_EQ(call->transport.writes(), 0);  // no state yet: no final checkpoint
  }
  EXPECT_EQ(table.size(), 3);  // slots stay until removed
  pool.Stop();                 // before the calls go: queued runs point at their transports
}

TEST(SessionTableTest, NoStreamAttachedDuringADrainEscapesIt) {
  // Four threads reserve and attach while the test thread starts the drain:
  // every stream that got a slot finishes with UNAVAILABLE, whether the drain
  // found it in the table (StartDrain) or it came after (Attach).
  constexpr int kThreads = 4, kCallsEach = 25;
  WorkerPool pool(2);
  SessionTable table(kThreads * kCallsEach, "p");
  absl::Mutex mutex;
  std::vector<std::unique_ptr<Call>> calls;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < kCallsEach; ++i) {
        absl::StatusOr<std::string> id = table.Reserve();
        if (!id.ok()) {
          EXPECT_EQ(id.status().code(), absl::StatusCode::kUnavailable);
          continue;
        }
        auto call = std::make_unique<Call>(*id, &pool);
        table.Attach(*id, call->stream);
        absl::MutexLock lock(&mutex);
        calls.push_back(std::move(call));
      }
    });
  }
  table.StartDrain();
  for (std::thread& thread : threads) thread.join();
  for (const std::unique_ptr<Call>& call : calls) {
    const std::optional<absl::Status> status = call->transport.AwaitFinish();
    EXPECT_EQ(status.value_or(absl::OkStatus()).code(), absl::StatusCode::kUnavailable)
        << call->stream->session_id() << (status.has_value() ? "" : ": never finished");
  }
  EXPECT_EQ(table.size(), static_cast<int>(calls.size()));
  pool.Stop();  // before the calls go: queued runs point at their transports
}

}  // namespace
}  // namespace mocap::server
