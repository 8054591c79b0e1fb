// AsyncSession (gRPC's completion-queue API, driven by the test's thread)
// against the real server on 127.0.0.1:0.
#include "client/lib/async_session.h"

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "client/lib/refiner_client.h"
#include "core/pipeline/refiner.h"
#include "gmock/gmock.h"
#include "grpcpp/completion_queue.h"
#include "gtest/gtest.h"
#include "proto/wire/frame_conversion.h"
#include "proto/wire/session_config.h"
#include "tests/server/test_server.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::client {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

// Records what the session reports; OnOpened sends the frames given to it
// (as the load test's resume does).
struct Recorder final : AsyncSession::Listener {
  void OnOpened(AsyncSession& session, const v1::SessionOpened& opened) override {
    skeleton = opened.skeleton().name();
    for (v1::Frame& frame : send_on_open) session.Send(std::move(frame));
    send_on_open.clear();
    if (close_on_open) session.Close();
  }
  void OnResponse(AsyncSession& /*session*/, const v1::RefineResponse& response) override {
    responses.push_back(response);
  }
  void OnEnded(AsyncSession& /*session*/, const absl::Status& ended_status) override {
    ++ended;
    status = ended_status;
  }
  std::vector<v1::Frame> send_on_open;
  bool close_on_open = false;
  std::string skeleton;
  std::vector<v1::RefineResponse> responses;
  int ended = 0;
  absl::Status status;
};

struct Fixture {
  explicit Fixture(server::ServerOptions options = {}) {
    absl::StatusOr<std::unique_ptr<testing::TestServer>> started =
        testing::TestServer::Start(options);
    EXPECT_TRUE(started.ok()) << started.status();
    if (!started.ok()) return;
    server = *std::move(started);
    ConnectionOptions connection;
    connection.server = server->address();
    connection.connect_timeout_s = 5.0;
    absl::StatusOr<std::unique_ptr<RefinerClient>> connected = RefinerClient::Connect(connection);
    EXPECT_TRUE(connected.ok()) << connected.status();
    if (connected.ok()) client = *std::move(connected);
  }
  // The owner's loop: handles completions until every session is idle (or
  // 20 s pass), then shuts the queue down and drains it.
  void RunUntilIdle(const std::vector<AsyncSession*>& sessions) {
    const absl::Time deadline = absl::Now() + absl::Seconds(20);
    auto all_idle = [&sessions] {
      for (const AsyncSession* session : sessions) {
        if (!session->idle()) return false;
      }
      return true;
    };
    while (!all_idle() && absl::Now() < deadline) {
      void* tag = nullptr;
      bool ok = false;
      const auto next = cq.AsyncNext(
          &tag, &ok,
          gpr_time_add(gpr_now(GPR_CLOCK_MONOTONIC), gpr_time_from_millis(50, GPR_TIMESPAN)));
      if (next == grpc::CompletionQueue::GOT_EVENT) AsyncSession::Dispatch(tag, ok);
    }
    EXPECT_TRUE(all_idle());
  }
  ~Fixture() {
    cq.Shutdown();
    void* tag = nullptr;
    bool ok = false;
    while (cq.Next(&tag, &ok)) AsyncSession::Dispatch(tag, ok);
  }
  std::unique_ptr<testing::TestServer> server;
  std::unique_ptr<RefinerClient> client;
  grpc::CompletionQueue cq;
};

v1::SessionOpen Open(const std::string& skeleton, pipeline::Method method) {
  pipeline::Options options;
  options.method = method;
  options.seed = 5;
  return wire::SessionOpenToProto(skeleton, options);
}

TEST(AsyncSession, DeliversTheSameResultsAsTheInProcessRefinerInOrder) {
  Fixture f;
  ASSERT_NE(f.client, nullptr);
  const v1::SessionOpen open = Open("cmu21", pipeline::Method::kDefault);
  const std::vector<v1::Frame> frames = testing::WalkFrames("cmu21", 1.0, 30.0, 9);
  Recorder recorder;
  std::unique_ptr<AsyncSession> session = AsyncSession::Start(*f.client, &f.cq, open, &recorder);
  // Queued before SessionOpened: written after the open, in order.
  for (const v1::Frame& frame : frames) session->Send(frame);
  session->Close();
  session->Close();  // idempotent
  f.RunUntilIdle({session.get()});
  EXPECT_EQ(recorder.ended, 1);
  EXPECT_THAT(recorder.status, IsOk());
  EXPECT_EQ(recorder.skeleton, "cmu21");
  EXPECT_TRUE(session->opened());
  EXPECT_EQ(session->queued_frames(), 0u);

  // Reference: the in-process Refiner through the same wire conversions.
  EXPECT_TRUE(testing::MatchesReference(recorder.responses, open, frames));
}

TEST(AsyncSession, SendOfACoreFrameMatchesItsProtoForm) {
  // Send(sequence, motion::Frame) goes through wire::FrameToProto: the
  // results equal those of the same frames sent as protos (the reference).
  Fixture f;
  ASSERT_NE(f.client, nullptr);
  const v1::SessionOpen open = Open("lower6", pipeline::Method::kKalman);
  const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 0.5, 30.0, 4);
  Recorder recorder;
  std::unique_ptr<AsyncSession> session = AsyncSession::Start(*f.client, &f.cq, open, &recorder);
  for (const v1::Frame& frame : frames) {
    absl::StatusOr<wire::DecodedFrame> decoded = wire::FrameFromProto(frame, 6, {});
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    session->Send(frame.sequence(), decoded->frame);
  }
  session->Close();
  f.RunUntilIdle({session.get()});
  EXPECT_THAT(recorder.status, IsOk());
  EXPECT_TRUE(testing::MatchesReference(recorder.responses, open, frames));
}

TEST(AsyncSession, RefusalsAndBadFramesEndWithClearErrors) {
  Fixture f;
  ASSERT_NE(f.client, nullptr);
  // A skeleton the server does not know: refused at the open.
  Recorder unknown;
  std::unique_ptr<AsyncSession> refused =
      AsyncSession::Start(*f.client, &f.cq, Open("kinect_v9", pipeline::Method::kTobit), &unknown);
  // A frame with a coordinate missing: the session ends naming it.
  Recorder bad_frame;
  v1::Frame bad = testing::WalkFrames("lower6", 0.1, 30.0, 7)[0];
  bad.mutable_positions_m()->RemoveLast();
  bad_frame.send_on_open.push_back(bad);
  std::unique_ptr<AsyncSession> session =
      AsyncSession::Start(*f.client, &f.cq, Open("lower6", pipeline::Method::kTobit), &bad_frame);
  f.RunUntilIdle({refused.get(), session.get()});
  EXPECT_FALSE(refused->opened());
  EXPECT_THAT(unknown.status,
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("opening the session")));
  EXPECT_THAT(std::string(unknown.status.message()), HasSubstr(f.server->address()));
  EXPECT_THAT(bad_frame.status, StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 1")));
  EXPECT_EQ(bad_frame.ended, 1);
}

TEST(AsyncSession, ASessionPastTheServersLimitIsRefused) {
  server::ServerOptions options;
  options.max_sessions = 1;
  Fixture f(options);
  ASSERT_NE(f.client, nullptr);
  // With one session open, max_sessions = 1 refuses the next one.
  Recorder first;
  std::unique_ptr<AsyncSession> open_one =
      AsyncSession::Start(*f.client, &f.cq, Open("lower6", pipeline::Method::kTobit), &first);
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  while (!open_one->opened() && absl::Now() < deadline) {
    void* tag = nullptr;
    bool ok = false;
    if (f.cq.AsyncNext(
            &tag, &ok,
            gpr_time_add(gpr_now(GPR_CLOCK_MONOTONIC), gpr_time_from_millis(50, GPR_TIMESPAN))) ==
        grpc::CompletionQueue::GOT_EVENT) {
      AsyncSession::Dispatch(tag, ok);
    }
  }
  ASSERT_TRUE(open_one->opened());
  Recorder second;
  std::unique_ptr<AsyncSession> too_many =
      AsyncSession::Start(*f.client, &f.cq, Open("lower6", pipeline::Method::kTobit), &second);
  open_one->Close();
  f.RunUntilIdle({open_one.get(), too_many.get()});
  EXPECT_THAT(first.status, IsOk());
  EXPECT_THAT(second.status, StatusIs(absl::StatusCode::kResourceExhausted, HasSubstr("maximum")));
}

// Handles completions until done() holds (or 20 s pass: the condition is
// about state, not speed).
bool PumpUntil(grpc::CompletionQueue& cq, const std::function<bool()>& done) {
  const absl::Time deadline = absl::Now() + absl::Seconds(20);
  while (!done() && absl::Now() < deadline) {
    void* tag = nullptr;
    bool ok = false;
    if (cq.AsyncNext(
            &tag, &ok,
            gpr_time_add(gpr_now(GPR_CLOCK_MONOTONIC), gpr_time_from_millis(50, GPR_TIMESPAN))) ==
        grpc::CompletionQueue::GOT_EVENT) {
      AsyncSession::Dispatch(tag, ok);
    }
  }
  return done();
}

int ResultCount(const Recorder& recorder) {
  int count = 0;
  for (const v1::RefineResponse& response : recorder.responses) count += response.has_result();
  return count;
}

// Paced like a station (the load test): once every frame written has its
// result, no read is posted until the next frame, which posts it right
// behind its write (the read's WINDOW_UPDATE then travels with the frame:
// docs/benchmarks.md, "Fewer syscalls per frame"). Every result still
// arrives, and Cancel and Close still end a session whose read waits.
TEST(AsyncSession, PostsTheNextReadWithTheNextFrameOnceEveryResultHasArrived) {
  Fixture f;
  ASSERT_NE(f.client, nullptr);
  const v1::SessionOpen open = Open("cmu21", pipeline::Method::kDefault);
  const std::vector<v1::Frame> frames = testing::WalkFrames("cmu21", 1.0, 30.0, 3);
  for (const bool cancel : {false, true}) {
    Recorder recorder;
    std::unique_ptr<AsyncSession> session = AsyncSession::Start(*f.client, &f.cq, open, &recorder);
    ASSERT_TRUE(PumpUntil(f.cq, [&session] { return session->opened(); }));
    EXPECT_FALSE(session->read_posted());  // nothing to wait for yet
    for (int k = 0; k < 5; ++k) {
      // A frame sent while the last one's write is still on the queue waits
      // for it (and so does its read): let that write complete first.
      ASSERT_TRUE(PumpUntil(f.cq, [&session] { return !session->writing(); }));
      session->Send(frames[static_cast<size_t>(k)]);
      EXPECT_TRUE(session->read_posted()) << "frame " << k + 1;
      ASSERT_TRUE(PumpUntil(f.cq, [&recorder, k] { return ResultCount(recorder) == k + 1; }));
      EXPECT_FALSE(session->read_posted()) << "after result " << k + 1;
    }
    if (cancel) {
      session->Cancel();
    } else {
      session->Close();
    }
    f.RunUntilIdle({session.get()});
    EXPECT_EQ(recorder.ended, 1);
    if (cancel) {
      EXPECT_THAT(recorder.status, StatusIs(absl::StatusCode::kCancelled, ::testing::_));
    } else {
      EXPECT_THAT(recorder.status, IsOk());
      ASSERT_FALSE(recorder.responses.empty());
      EXPECT_TRUE(recorder.responses.back().has_summary());
    }
  }
}

TEST(AsyncSession, CancelEndsAnOpenSessionAndFreesItOnTheServer) {
  Fixture f;
  ASSERT_NE(f.client, nullptr);
  Recorder recorder;
  std::unique_ptr<AsyncSession> session =
      AsyncSession::Start(*f.client, &f.cq, Open("lower6", pipeline::Method::kTobit), &recorder);
  session->Send(testing::WalkFrames("lower6", 0.1, 30.0, 2)[0]);
  session->Cancel();
  f.RunUntilIdle({session.get()});
  EXPECT_EQ(recorder.ended, 1);
  EXPECT_THAT(recorder.status, StatusIs(absl::StatusCode::kCancelled, ::testing::_));
  // The server frees the session (checked by state, up to 10 s).
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  while (f.server->server().active_sessions() > 0 && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  EXPECT_EQ(f.server->server().active_sessions(), 0);
}

}  // namespace
}  // namespace mocap::client
