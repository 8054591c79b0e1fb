#include "server/session_stream.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <functional>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/worker_pool.h"
#include "tests/server/requests.h"

namespace mocap::server {
namespace {

using ::mocap::testing::FrameRequest;

// Records what the stream asks of gRPC and checks the callback API's rules:
// one read and one write in flight, nothing after Finish, Finish once.
class FakeTransport final : public StreamTransport {
 public:
  struct State {
    bool read_pending = false;
    bool write_pending = false;
    bool finished = false;
    int reads_started = 0;
    int writes_started = 0;
  };

  void StartRead(v1::RefineRequest* request) override {
    absl::MutexLock lock(&mutex_);
    if (pending_read_ != nullptr || finished_) ++violations_;
    pending_read_ = request;
    ++reads_started_;
    operations_.push_back('R');
  }
  void StartWrite(const v1::RefineResponse* response) override {
    absl::MutexLock lock(&mutex_);
    if (pending_write_ != nullptr || finished_) ++violations_;
    pending_write_ = response;
    written_.push_back(*response);
    operations_.push_back('W');
  }
  void Finish(const absl::Status& status) override {
    absl::MutexLock lock(&mutex_);
    if (finished_ || pending_write_ != nullptr) ++violations_;
    finished_ = true;
    status_ = status;
  }
  void Cancel() override {
    absl::MutexLock lock(&mutex_);
    ++cancels_;
  }
  int cancels() {
    absl::MutexLock lock(&mutex_);
    return cancels_;
  }

  // The test's side of gRPC: completes the pending read with a message.
  void DeliverRead(SessionStream& stream, const v1::RefineRequest& request) {
    {
      absl::MutexLock lock(&mutex_);
      ASSERT_NE(pending_read_, nullptr) << "no read in flight";
      *pending_read_ = request;
      pending_read_ = nullptr;
    }
    stream.OnReadDone(true);
  }
  // The client half-closes.
  void EndReads(SessionStream& stream) {
    {
      absl::MutexLock lock(&mutex_);
      pending_read_ = nullptr;
    }
    stream.OnReadDone(false);
  }
  void CompleteWrite(SessionStream& stream, bool ok) {
    {
      absl::MutexLock lock(&mutex_);
      ASSERT_NE(pending_write_, nullptr) << "no write in flight";
      pending_write_ = nullptr;
    }
    stream.OnWriteDone(ok);
  }

  State state() {
    absl::MutexLock lock(&mutex_);
    return {pending_read_ != nullptr, pending_write_ != nullptr, finished_, reads_started_,
            static_cast<int>(written_.size())};
  }
  std::vector<v1::RefineResponse> written() {
    absl::MutexLock lock(&mutex_);
    return written_;
  }
  absl::Status status() {
    absl::MutexLock lock(&mutex_);
    return status_;
  }
  int violations() {
    absl::MutexLock lock(&mutex_);
    return violations_;
  }
  // Every StartRead ('R') and StartWrite ('W') in call order.
  std::string operations() {
    absl::MutexLock lock(&mutex_);
    return operations_;
  }

 private:
  absl::Mutex mutex_;
  v1::RefineRequest* pending_read_ ABSL_GUARDED_BY(mutex_) = nullptr;
  const v1::RefineResponse* pending_write_ ABSL_GUARDED_BY(mutex_) = nullptr;
  std::vector<v1::RefineResponse> written_ ABSL_GUARDED_BY(mutex_);
  bool finished_ ABSL_GUARDED_BY(mutex_) = false;
  absl::Status status_ ABSL_GUARDED_BY(mutex_);
  int violations_ ABSL_GUARDED_BY(mutex_) = 0;
  int reads_started_ ABSL_GUARDED_BY(mutex_) = 0;
  int cancels_ ABSL_GUARDED_BY(mutex_) = 0;
  std::string operations_ ABSL_GUARDED_BY(mutex_);
};

// Answers each frame with a result of the same sequence; can hold the worker
// at a chosen sequence and fail at another.
class EchoHandler final : public SessionHandler {
 public:
  struct Control {
    absl::Mutex mutex;
    std::vector<uint64_t> handled ABSL_GUARDED_BY(mutex);
    absl::Notification entered_gate;                // the worker reached gate_sequence
    absl::Notification open_gate;                   // lets it go on
    uint64_t gate_sequence = 0;                     // 0: no gate
    uint64_t fail_sequence = 0;                     // 0: never fails
    uint64_t bad_alloc_sequence = 0;                // throws std::bad_alloc there; 0: never
    size_t checkpoint_bytes = 0;                    // Checkpoint.state of this many bytes
    bool cheap = false;                             // what SessionHandler::cheap says
    double nominal_rate_hz = 0.0;                   // what SessionHandler::nominal_rate_hz says
    std::vector<int> nices ABSL_GUARDED_BY(mutex);  // the handling thread's nice, per frame
    std::vector<std::thread::id> threads ABSL_GUARDED_BY(mutex);  // of each handled frame
    int handled_count() {
      absl::MutexLock lock(&mutex);
      return static_cast<int>(handled.size());
    }
  };

  explicit EchoHandler(Control* control) : control_(control) {}

  absl::Status Handle(const v1::RefineRequest& request, int64_t /*queue_us*/,
                      std::vector<v1::RefineResponse>& out, FrameOutcome* outcome) override {
    const uint64_t sequence = request.frame().sequence();
    if (control_->gate_sequence != 0 && sequence == control_->gate_sequence) {
      control_->entered_gate.Notify();
      control_->open_gate.WaitForNotification();
    }
    {
      absl::MutexLock lock(&control_->mutex);
      control_->handled.push_back(sequence);
      control_->threads.push_back(std::this_thread::get_id());
      control_->nices.push_back(getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid))));
    }
    if (outcome != nullptr) *outcome = FrameOutcome::kRefined;
    if (sequence == control_->bad_alloc_sequence) throw std::bad_alloc();
    if (sequence == control_->fail_sequence) {
      return absl::InvalidArgumentError(absl::StrCat("frame ", sequence, ": bad"));
    }
    out.emplace_back().mutable_result()->set_sequence(sequence);
    last_ = sequence;
    summary_.set_frames_refined(summary_.frames_refined() + 1);
    return absl::OkStatus();
  }
  void End(std::vector<v1::RefineResponse>& out) override {
    *out.emplace_back().mutable_summary() = summary_;
  }
  void AppendCheckpoint(std::vector<v1::RefineResponse>& out) override {
    v1::Checkpoint* checkpoint = out.emplace_back().mutable_checkpoint();
    checkpoint->set_last_sequence(last_);
    checkpoint->set_state(std::string(control_->checkpoint_bytes, 'c'));
  }
  const v1::SessionSummary& summary() const override { return summary_; }
  bool cheap() const override { return control_->cheap; }
  double nominal_rate_hz() const override { return control_->nominal_rate_hz; }

 private:
  Control* const control_;
  uint64_t last_ = 0;
  v1::SessionSummary summary_;
};

struct Fixture {
  explicit Fixture(int inbox_capacity = 8, int outbox_capacity = 8, bool run_inline = false,
                   const std::function<void(SessionStream::Options&)>& configure = {})
      : pool(2) {
    control.cheap = run_inline;
    SessionStream::Options options;
    options.run_cheap_inline = run_inline;
    options.session_id = "test";
    options.inbox_capacity = inbox_capacity;
    options.outbox_capacity = outbox_capacity;
    options.max_messages_per_run = 3;
    if (configure) configure(options);
    SessionStreamHooks hooks;
    hooks.on_inbox_change = [this](int delta) { inbox_total += delta; };
    hooks.on_over_rate_frame = [this] { ++over_rate; };
    hooks.on_finish = [this](const absl::Status&, const v1::SessionSummary&) { ++finish_hooks; };
    stream = std::make_shared<SessionStream>(options, std::make_unique<EchoHandler>(&control),
                                             &transport, &pool, hooks);
    stream->Start();
  }
  ~Fixture() {
    if (!control.open_gate.HasBeenNotified()) control.open_gate.Notify();
    pool.Stop();
  }

  // Waits (up to 10 s: the condition is about state, not speed) until pred
  // holds, completing each write that appears when complete_writes.
  bool WaitUntil(const std::function<bool(const FakeTransport::State&)>& pred,
                 bool complete_writes = true) {
    const absl::Time deadline = absl::Now() + absl::Seconds(10);
    while (absl::Now() < deadline) {
      const FakeTransport::State state = transport.state();
      if (pred(state)) return true;
      if (complete_writes && state.write_pending) {
        transport.CompleteWrite(*stream, true);
      } else {
        absl::SleepFor(absl::Milliseconds(1));
      }
    }
    return false;
  }
  void Deliver(uint64_t sequence) {
    ASSERT_TRUE(WaitUntil([](const FakeTransport::State& s) { return s.read_pending; }));
    transport.DeliverRead(*stream, FrameRequest(sequence));
  }
  void CloseAndFinish() {
    transport.EndReads(*stream);
    ASSERT_TRUE(WaitUntil([](const FakeTransport::State& s) { return s.finished; }));
  }

  FakeTransport transport;
  EchoHandler::Control control;
  WorkerPool pool;
  std::atomic<int> inbox_total{0};
  std::atomic<int> finish_hooks{0};
  std::atomic<int> over_rate{0};
  std::shared_ptr<SessionStream> stream;
};

std::vector<uint64_t> ResultSequences(const std::vector<v1::RefineResponse>& responses) {
  std::vector<uint64_t> sequences;
  for (const v1::RefineResponse& response : responses) {
    if (response.has_result()) sequences.push_back(response.result().sequence());
  }
  return sequences;
}

std::vector<uint64_t> Range(uint64_t first, uint64_t last) {
  std::vector<uint64_t> out;
  for (uint64_t s = first; s <= last; ++s) out.push_back(s);
  return out;
}

// The flow guarantees hold whether a session runs on the pool (false) or in
// the reaction that read its frame (true: a cheap session).
class SessionStreamOnPoolAndInline : public ::testing::TestWithParam<bool> {};

TEST_P(SessionStreamOnPoolAndInline, HandlesMessagesInOrderAndFinishesOkAfterTheLastWrite) {
  Fixture f(8, 8, GetParam());
  for (uint64_t sequence = 1; sequence <= 40; ++sequence) f.Deliver(sequence);
  f.CloseAndFinish();
  const std::vector<v1::RefineResponse> written = f.transport.written();
  EXPECT_EQ(ResultSequences(written), Range(1, 40));
  ASSERT_FALSE(written.empty());
  ASSERT_TRUE(written.back().has_summary());
  EXPECT_EQ(written.back().summary().frames_refined(), 40u);
  EXPECT_TRUE(f.transport.status().ok());
  EXPECT_EQ(f.transport.violations(), 0);
  EXPECT_EQ(f.inbox_total.load(), 0);
  EXPECT_EQ(f.finish_hooks.load(), 1);
  EXPECT_TRUE(f.stream->finished());
}

TEST(SessionStream, AFullInboxStopsReadingUntilTheWorkerCatchesUp) {
  Fixture f(/*inbox_capacity=*/4);
  f.control.gate_sequence = 1;
  f.Deliver(1);
  f.control.entered_gate.WaitForNotification();  // the worker holds frame 1
  // Frames 2..5 fill the inbox of 4; after the fourth no read is issued
  // (checked synchronously: reads are issued inside OnReadDone).
  for (uint64_t sequence = 2; sequence <= 5; ++sequence) f.Deliver(sequence);
  EXPECT_FALSE(f.transport.state().read_pending);
  EXPECT_EQ(f.transport.state().reads_started, 5);  // the first + one after each of 1..4
  EXPECT_EQ(f.inbox_total.load(), 4);
  // The worker goes on: it takes frames from the inbox, so reading resumes
  // and nothing was dropped.
  f.control.open_gate.Notify();
  for (uint64_t sequence = 6; sequence <= 9; ++sequence) f.Deliver(sequence);
  f.CloseAndFinish();
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 9));
  EXPECT_EQ(f.transport.violations(), 0);
}

TEST_P(SessionStreamOnPoolAndInline, AFullOutboxPausesTheWorkerAndThenTheReads) {
  Fixture f(/*inbox_capacity=*/3, /*outbox_capacity=*/2, GetParam());
  // No write completes: the worker stops after 2 responses (outbox full), the
  // inbox fills with 3 more frames, and then reading stops.
  uint64_t delivered = 0;
  while (true) {
    ASSERT_TRUE(f.WaitUntil(
        [&f](const FakeTransport::State& s) {
          return s.read_pending || f.control.handled_count() == 2;
        },
        /*complete_writes=*/false));
    if (!f.transport.state().read_pending) break;
    ASSERT_LT(delivered, 20u) << "reading never stopped";
    f.transport.DeliverRead(*f.stream, FrameRequest(++delivered));
  }
  EXPECT_EQ(delivered, 5u);
  EXPECT_EQ(f.control.handled_count(), 2);
  EXPECT_EQ(f.transport.state().writes_started, 1);  // one write in flight, one queued
  // Writes drain the outbox; everything read is refined, in order.
  for (uint64_t sequence = 6; sequence <= 12; ++sequence) f.Deliver(sequence);
  f.CloseAndFinish();
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 12));
  EXPECT_EQ(f.transport.violations(), 0);
}

TEST_P(SessionStreamOnPoolAndInline, AnErrorIsSentAfterTheResultsBeforeIt) {
  Fixture f(8, 8, GetParam());
  f.control.fail_sequence = 3;
  for (uint64_t sequence = 1; sequence <= 6; ++sequence) {
    if (!f.WaitUntil([](const FakeTransport::State& s) { return s.read_pending || s.finished; }) ||
        f.transport.state().finished) {
      break;
    }
    f.transport.DeliverRead(*f.stream, FrameRequest(sequence));
  }
  ASSERT_TRUE(f.WaitUntil([](const FakeTransport::State& s) { return s.finished; }));
  EXPECT_EQ(f.transport.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 2));
  absl::MutexLock lock(&f.control.mutex);
  EXPECT_EQ(f.control.handled, Range(1, 3));  // frames after the bad one are not handled
  EXPECT_EQ(f.transport.violations(), 0);
}

TEST_P(SessionStreamOnPoolAndInline, CancelWithAWriteInFlightFinishesWhenTheWriteReturns) {
  Fixture f(8, 8, GetParam());
  f.Deliver(1);
  ASSERT_TRUE(f.WaitUntil([](const FakeTransport::State& s) { return s.write_pending; },
                          /*complete_writes=*/false));
  f.stream->OnCancel();
  EXPECT_FALSE(f.transport.state().finished);  // Finish must wait for the write
  f.transport.CompleteWrite(*f.stream, /*ok=*/false);
  EXPECT_TRUE(f.transport.state().finished);
  EXPECT_EQ(f.transport.status().code(), absl::StatusCode::kCancelled);
  f.transport.EndReads(*f.stream);  // gRPC fails the outstanding read afterwards
  EXPECT_EQ(f.transport.violations(), 0);
  EXPECT_EQ(f.finish_hooks.load(), 1);
}

TEST_P(SessionStreamOnPoolAndInline, DrainSendsAFinalCheckpointThenUnavailable) {
  Fixture f(8, 8, GetParam());
  f.Deliver(1);
  f.Deliver(2);
  ASSERT_TRUE(f.WaitUntil([&f](const FakeTransport::State& s) {
    return s.writes_started == 2 && !s.write_pending && f.control.handled_count() == 2;
  }));
  f.stream->RequestDrain();
  ASSERT_TRUE(f.WaitUntil([](const FakeTransport::State& s) { return s.finished; }));
  const std::vector<v1::RefineResponse> written = f.transport.written();
  ASSERT_EQ(written.size(), 3u);
  ASSERT_TRUE(written.back().has_checkpoint());
  EXPECT_EQ(written.back().checkpoint().last_sequence(), 2u);
  EXPECT_EQ(f.transport.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(f.transport.violations(), 0);
}

INSTANTIATE_TEST_SUITE_P(RunPlaces, SessionStreamOnPoolAndInline, ::testing::Bool(),
                         [](const ::testing::TestParamInfo<bool>& info) {
                           return info.param ? "Inline" : "Pool";
                         });

// Delivers frames 1..count one at a time, each after the previous result was
// written, and returns the thread that handled each.
std::vector<std::thread::id> HandleOneByOne(Fixture& f, int count) {
  for (int k = 1; k <= count; ++k) {
    f.Deliver(static_cast<uint64_t>(k));
    EXPECT_TRUE(f.WaitUntil(
        [k](const FakeTransport::State& s) { return s.writes_started == k && !s.write_pending; }));
  }
  f.CloseAndFinish();
  absl::MutexLock lock(&f.control.mutex);
  return f.control.threads;
}

TEST(SessionStream, ACheapSessionRunsOnTheThreadThatReadItsFrame) {
  Fixture f(8, 8, /*run_inline=*/true);
  const std::vector<std::thread::id> threads = HandleOneByOne(f, 10);
  ASSERT_EQ(threads.size(), 10u);
  // Frame 1 runs on the pool: whether a session is cheap is known only after
  // its first message. Frame 2 may still find that run going. From frame 3
  // on, each frame arrives with the stream idle and runs inside OnReadDone,
  // i.e. on this thread (the fake's read completion).
  EXPECT_NE(threads[0], std::this_thread::get_id());
  for (size_t k = 2; k < threads.size(); ++k) {
    EXPECT_EQ(threads[k], std::this_thread::get_id()) << "frame " << k + 1;
  }
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 10));
  EXPECT_EQ(f.transport.violations(), 0);
}

// gRPC 1.51 writes a stream's WINDOW_UPDATE as soon as a read is posted with
// nothing buffered; a write started just before leaves in the same sendmsg
// (docs/benchmarks.md, "Fewer syscalls per frame"). So an inline run starts
// the result's write first and posts the next read after it.
TEST(SessionStream, AnInlineRunStartsTheResultsWriteBeforeTheNextRead) {
  Fixture f(8, 8, /*run_inline=*/true);
  for (uint64_t k = 1; k <= 8; ++k) {
    f.Deliver(k);
    ASSERT_TRUE(f.WaitUntil([k](const FakeTransport::State& s) {
      return s.writes_started == static_cast<int>(k) && !s.write_pending && s.read_pending;
    }));
    // From frame 3 on the run is inline (ACheapSessionRunsOnTheThreadThatReadItsFrame):
    // OnReadDone returned with the result's write and then the read started.
    if (k >= 3) {
      const std::string operations = f.transport.operations();
      ASSERT_GE(operations.size(), 2u);
      EXPECT_EQ(operations.substr(operations.size() - 2), "WR") << "frame " << k;
    }
  }
  f.CloseAndFinish();
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 8));
  EXPECT_EQ(f.transport.violations(), 0);
}

// On the pool the next read is posted at once, before the worker handles the
// frame, so reading goes on while a DE frame takes milliseconds.
TEST(SessionStream, OnThePoolTheNextReadIsPostedBeforeTheFrameIsHandled) {
  Fixture f(8, 8, /*run_inline=*/false);
  f.control.gate_sequence = 1;
  f.Deliver(1);
  f.control.entered_gate.WaitForNotification();  // the worker holds frame 1
  EXPECT_TRUE(f.transport.state().read_pending);
  EXPECT_EQ(f.transport.operations(), "RR");  // the first read, then the one after frame 1
  f.control.open_gate.Notify();
  f.CloseAndFinish();
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 1));
  EXPECT_EQ(f.transport.violations(), 0);
}

// A cheap session that sends beyond its frame-rate bound: the frames beyond
// it are never refined inline but on the pool's kLow threads (nice 19), after
// the sessions within their bounds; every result still comes, in order. The
// numbers: rate 0.001 Hz with factor 1 accrues 0.001 tokens per second (none
// within the test), burst 3000 s is a capacity of 3 frames; the bound starts
// after frame 1 (the message that tells the rate), so frames 2-4 are within,
// 5-10 beyond.
TEST(SessionStream, FramesBeyondTheRateBoundRunOnLowPriorityThreadsNeverInline) {
  Fixture f(8, 8, /*run_inline=*/true, [](SessionStream::Options& options) {
    options.frame_rate = {/*factor=*/1.0, /*burst_s=*/3000.0};
  });
  f.control.nominal_rate_hz = 0.001;
  const std::vector<std::thread::id> threads = HandleOneByOne(f, 10);
  ASSERT_EQ(threads.size(), 10u);
  EXPECT_EQ(f.over_rate.load(), 6);
  std::vector<int> nices;
  {
    absl::MutexLock lock(&f.control.mutex);
    nices = f.control.nices;
  }
  for (size_t k = 2; k < 4; ++k) {
    EXPECT_EQ(threads[k], std::this_thread::get_id()) << "frame " << k + 1;
  }
  for (size_t k = 4; k < threads.size(); ++k) {
    EXPECT_NE(threads[k], std::this_thread::get_id()) << "frame " << k + 1;
    EXPECT_EQ(nices[k], WorkerPool::kLowPriorityNice) << "frame " << k + 1;
  }
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 10));
  EXPECT_EQ(f.transport.violations(), 0);
}

// Without a known rate (0) no bound applies, whatever the factor.
TEST(SessionStream, AnUnknownRateIsNotBounded) {
  Fixture f(8, 8, /*run_inline=*/false, [](SessionStream::Options& options) {
    options.frame_rate = {/*factor=*/1.0, /*burst_s=*/0.0};
  });
  f.control.nominal_rate_hz = 0.0;
  const std::vector<std::thread::id> threads = HandleOneByOne(f, 10);
  EXPECT_EQ(threads.size(), 10u);
  EXPECT_EQ(f.over_rate.load(), 0);
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 10));
}

TEST(SessionStream, AnExpensiveSessionAlwaysRunsOnThePool) {
  Fixture f(8, 8, /*run_inline=*/true);
  f.control.cheap = false;  // e.g. a DE method: milliseconds per frame
  const std::vector<std::thread::id> threads = HandleOneByOne(f, 10);
  ASSERT_EQ(threads.size(), 10u);
  for (size_t k = 0; k < threads.size(); ++k) {
    EXPECT_NE(threads[k], std::this_thread::get_id()) << "frame " << k + 1;
  }
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 10));
  EXPECT_EQ(f.transport.violations(), 0);
}

// An allocation failure while the handler works (a huge state, the
// machine out of memory) ends that session with RESOURCE_EXHAUSTED, after
// what it had already produced; the process and other sessions go on.
TEST(SessionStream, AnAllocationFailureEndsOnlyThatSessionWithResourceExhausted) {
  Fixture f;
  f.control.bad_alloc_sequence = 3;
  for (uint64_t sequence = 1; sequence <= 3; ++sequence) f.Deliver(sequence);
  ASSERT_TRUE(f.WaitUntil([](const FakeTransport::State& s) { return s.finished; }));
  EXPECT_EQ(f.transport.status().code(), absl::StatusCode::kResourceExhausted)
      << f.transport.status();
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 2));
  EXPECT_EQ(f.transport.violations(), 0);

  Fixture other;
  for (uint64_t sequence = 1; sequence <= 5; ++sequence) other.Deliver(sequence);
  other.CloseAndFinish();
  EXPECT_TRUE(other.transport.status().ok());
  EXPECT_EQ(ResultSequences(other.transport.written()), Range(1, 5));
}

// A response above the message limit is never handed to gRPC (which would
// fail the write and make the end look like the client's): the session ends
// RESOURCE_EXHAUSTED naming the limit.
TEST(SessionStream, AResponseAboveTheMessageLimitEndsTheSessionNamingTheLimit) {
  Fixture f(8, 8, false, [](SessionStream::Options& options) { options.max_message_bytes = 1000; });
  f.control.checkpoint_bytes = 2000;
  f.Deliver(1);
  f.stream->RequestDrain();
  ASSERT_TRUE(f.WaitUntil([](const FakeTransport::State& s) { return s.finished; }));
  EXPECT_EQ(f.transport.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(std::string(f.transport.status().message()),
              ::testing::HasSubstr("--max_message_bytes"));
  for (const v1::RefineResponse& response : f.transport.written()) {
    EXPECT_FALSE(response.has_checkpoint());
  }
}

// The outbox is bounded in bytes as well as in messages: with room for 100
// messages but 3 responses' bytes, a client that never reads pins 3.
TEST(SessionStream, TheOutboxIsBoundedInBytes) {
  v1::RefineResponse one;
  one.mutable_result()->set_sequence(5);  // sequences 1..9 encode alike
  const int64_t bytes = static_cast<int64_t>(one.ByteSizeLong());
  Fixture f(/*inbox_capacity=*/3, /*outbox_capacity=*/100, false,
            [bytes](SessionStream::Options& options) { options.outbox_bytes = 3 * bytes; });
  for (uint64_t sequence = 1; sequence <= 6; ++sequence) {
    ASSERT_TRUE(f.WaitUntil([](const FakeTransport::State& s) { return s.read_pending; },
                            /*complete_writes=*/false));
    f.transport.DeliverRead(*f.stream, FrameRequest(sequence));
  }
  // 3 handled (the outbox is full: one in flight, two queued), 3 in the inbox.
  ASSERT_TRUE(
      f.WaitUntil([&f](const FakeTransport::State&) { return f.control.handled_count() == 3; },
                  /*complete_writes=*/false));
  absl::SleepFor(absl::Milliseconds(50));  // a wrong bound would let the worker go on
  EXPECT_EQ(f.control.handled_count(), 3);
  EXPECT_FALSE(f.transport.state().read_pending);
  f.CloseAndFinish();
  EXPECT_EQ(ResultSequences(f.transport.written()), Range(1, 6));
}

// A stream that sends nothing within open_timeout, or on which nothing moves
// for idle_timeout, ends DEADLINE_EXCEEDED; a write stuck behind a client that
// does not read is cancelled first. `now` is passed in: no waiting.
TEST(SessionStream, CheckTimeoutsEndsSilentAndIdleStreams) {
  {
    Fixture f(8, 8, false,
              [](SessionStream::Options& options) { options.open_timeout = absl::Seconds(10); });
    EXPECT_FALSE(f.stream->CheckTimeouts(absl::Now()));
    EXPECT_TRUE(f.stream->CheckTimeouts(absl::Now() + absl::Seconds(11)));
    EXPECT_TRUE(f.transport.state().finished);
    EXPECT_EQ(f.transport.status().code(), absl::StatusCode::kDeadlineExceeded);
    EXPECT_THAT(std::string(f.transport.status().message()),
                ::testing::HasSubstr("--open_timeout_s"));
  }
  {
    Fixture f(8, 8, false, [](SessionStream::Options& options) {
      options.open_timeout = absl::Seconds(10);
      options.idle_timeout = absl::Seconds(60);
    });
    f.Deliver(1);  // its result's write stays in flight: the client does not read
    ASSERT_TRUE(f.WaitUntil([](const FakeTransport::State& s) { return s.write_pending; },
                            /*complete_writes=*/false));
    EXPECT_FALSE(f.stream->CheckTimeouts(absl::Now() + absl::Seconds(30)));  // opened, not idle
    EXPECT_TRUE(f.stream->CheckTimeouts(absl::Now() + absl::Seconds(61)));
    EXPECT_EQ(f.transport.cancels(), 1);
    EXPECT_FALSE(f.transport.state().finished);   // not with a write in flight
    f.transport.CompleteWrite(*f.stream, false);  // what the cancellation does
    EXPECT_TRUE(f.transport.state().finished);
    EXPECT_EQ(f.transport.status().code(), absl::StatusCode::kDeadlineExceeded);
    EXPECT_THAT(std::string(f.transport.status().message()),
                ::testing::HasSubstr("--idle_timeout_s"));
    EXPECT_EQ(f.transport.violations(), 0);
  }
}

}  // namespace
}  // namespace mocap::server
