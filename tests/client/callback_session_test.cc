// CallbackSession (gRPC's callback API) against the real server on 127.0.0.1:0.
#include "client/lib/callback_session.h"

#include <memory>
#include <string>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "client/lib/refiner_client.h"
#include "core/pipeline/refiner.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/wire/session_config.h"
#include "tests/server/test_server.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::client {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

struct Collected {
  absl::Mutex mutex;
  std::vector<v1::RefineResponse> responses ABSL_GUARDED_BY(mutex);
};

ResponseCallback Collect(Collected& collected) {
  return [&collected](const v1::RefineResponse& response) {
    absl::MutexLock lock(&collected.mutex);
    collected.responses.push_back(response);
  };
}

struct Fixture {
  Fixture() {
    absl::StatusOr<std::unique_ptr<testing::TestServer>> started = testing::TestServer::Start({});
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
  std::unique_ptr<testing::TestServer> server;
  std::unique_ptr<RefinerClient> client;
};

SessionOptions Options(const std::string& skeleton, pipeline::Method method) {
  SessionOptions options;
  options.skeleton = skeleton;
  options.refiner.method = method;
  options.refiner.seed = 5;
  return options;
}

TEST(CallbackSession, DeliversTheSameResultsAsTheInProcessRefinerInOrder) {
  Fixture f;
  ASSERT_NE(f.client, nullptr);
  for (const pipeline::Method method : {pipeline::Method::kDefault, pipeline::Method::kTobit}) {
    Collected collected;
    const SessionOptions options = Options("cmu21", method);
    absl::StatusOr<std::unique_ptr<CallbackSession>> session =
        CallbackSession::Open(*f.client, options, Collect(collected));
    ASSERT_THAT(session.status(), IsOk());
    EXPECT_EQ((*session)->opened().skeleton().name(), "cmu21");
    // All frames are queued at once: Send does not wait for the network.
    const std::vector<v1::Frame> frames = testing::WalkFrames("cmu21", 1.0, 30.0, 9);
    for (const v1::Frame& frame : frames) ASSERT_THAT((*session)->Send(frame), IsOk());
    ASSERT_THAT((*session)->Close(), IsOk());
    EXPECT_THAT((*session)->Close(), IsOk());  // idempotent
    EXPECT_TRUE((*session)->ended());
    EXPECT_EQ((*session)->queued_frames(), 0u);

    // Reference: the in-process Refiner through the same wire conversions.
    absl::MutexLock lock(&collected.mutex);
    EXPECT_TRUE(testing::MatchesReference(
        collected.responses, wire::SessionOpenToProto(options.skeleton, options.refiner), frames));
  }
}

TEST(CallbackSession, ASmallQueueStillDeliversEveryFrame) {
  Fixture f;
  ASSERT_NE(f.client, nullptr);
  Collected collected;
  CallbackSession::Options options;
  options.max_queued_frames = 1;  // every Send past the first waits for a write
  absl::StatusOr<std::unique_ptr<CallbackSession>> session = CallbackSession::Open(
      *f.client,
      wire::SessionOpenToProto("lower6", Options("lower6", pipeline::Method::kKalman).refiner),
      Collect(collected), options);
  ASSERT_THAT(session.status(), IsOk());
  const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 2.0, 30.0, 4);
  for (const v1::Frame& frame : frames) ASSERT_THAT((*session)->Send(frame), IsOk());
  ASSERT_THAT((*session)->Close(), IsOk());
  absl::MutexLock lock(&collected.mutex);
  const std::vector<v1::RefinedFrame> results = testing::Results(collected.responses);
  ASSERT_EQ(results.size(), frames.size());
  for (size_t k = 0; k < results.size(); ++k) EXPECT_EQ(results[k].sequence(), k + 1);
}

TEST(CallbackSession, RefusalsAndBadFramesComeBackAsClearErrors) {
  Fixture f;
  ASSERT_NE(f.client, nullptr);
  absl::StatusOr<std::unique_ptr<CallbackSession>> refused =
      CallbackSession::Open(*f.client, Options("kinect_v9", pipeline::Method::kTobit), nullptr);
  EXPECT_THAT(refused.status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("opening the session")));
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr(f.server->address()));

  absl::StatusOr<std::unique_ptr<CallbackSession>> session =
      CallbackSession::Open(*f.client, Options("lower6", pipeline::Method::kTobit), nullptr);
  ASSERT_THAT(session.status(), IsOk());
  v1::Frame bad = testing::WalkFrames("lower6", 0.1, 30.0, 7)[0];
  bad.mutable_positions_m()->RemoveLast();
  ASSERT_THAT((*session)->Send(bad), IsOk());  // queued; the error comes back asynchronously
  EXPECT_THAT((*session)->Close(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 1")));
  EXPECT_THAT((*session)->Send(bad),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 1")));
  EXPECT_THAT((*session)->final_status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 1")));
}

TEST(CallbackSession, DestroyingAnOpenSessionCancelsIt) {
  Fixture f;
  ASSERT_NE(f.client, nullptr);
  {
    absl::StatusOr<std::unique_ptr<CallbackSession>> session =
        CallbackSession::Open(*f.client, Options("lower6", pipeline::Method::kTobit), nullptr);
    ASSERT_THAT(session.status(), IsOk());
    ASSERT_THAT((*session)->Send(testing::WalkFrames("lower6", 0.1, 30.0, 2)[0]), IsOk());
  }  // the destructor cancels and waits for gRPC's OnDone
  // The server frees the session (checked by state, up to 10 s).
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  while (f.server->server().active_sessions() > 0 && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  EXPECT_EQ(f.server->server().active_sessions(), 0);
}

}  // namespace
}  // namespace mocap::client
