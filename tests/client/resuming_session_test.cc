// ResumingSession against in-process servers: a drained or stopped server
// hands the session to another replica with nothing lost or duplicated.
#include "client/lib/resuming_session.h"

#include <memory>
#include <string>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/wire/frame_conversion.h"
#include "tests/server/test_server.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::client {
namespace {

using ::mocap::testing::IsOk;

std::unique_ptr<testing::TestServer> StartServer() {
  absl::StatusOr<std::unique_ptr<testing::TestServer>> server = testing::TestServer::Start({});
  EXPECT_TRUE(server.ok()) << server.status();
  return server.ok() ? *std::move(server) : nullptr;
}

SessionOptions Method(const std::string& name, int lag_ms) {
  SessionOptions options;
  options.skeleton = "lower6";
  const pipeline::MethodChoice choice = *pipeline::ParseMethodName(name);
  options.refiner.method = choice.method;
  options.refiner.bone_lengths = choice.bone_lengths;
  options.refiner.lag_ms = lag_ms;
  options.refiner.seed = 9;
  options.checkpoint_interval_frames = 6;
  return options;
}

struct Delivered {
  absl::Mutex mutex;
  std::vector<v1::RefinedFrame> results ABSL_GUARDED_BY(mutex);
  int checkpoints ABSL_GUARDED_BY(mutex) = 0;
  int summaries ABSL_GUARDED_BY(mutex) = 0;
};

ResponseCallback Collect(Delivered& delivered) {
  return [&delivered](const v1::RefineResponse& response) {
    absl::MutexLock lock(&delivered.mutex);
    if (response.has_result()) delivered.results.push_back(response.result());
    if (response.has_checkpoint()) ++delivered.checkpoints;
    if (response.has_summary()) ++delivered.summaries;
  };
}

// The delivered results are the in-process refiner's, each sequence once.
void ExpectSameAsUninterrupted(Delivered& delivered, const SessionOptions& options,
                               const std::vector<v1::Frame>& frames) {
  const std::vector<v1::RefinedFrame> expected = testing::ReferenceResults(
      wire::SessionOpenToProto(options.skeleton, options.refiner, 0), frames, {});
  absl::MutexLock lock(&delivered.mutex);
  ASSERT_EQ(delivered.results.size(), expected.size());
  for (size_t k = 0; k < expected.size(); ++k) {
    EXPECT_TRUE(testing::SameRefinedValues(delivered.results[k], expected[k])) << k;
  }
  EXPECT_EQ(delivered.summaries, 1);
}

std::vector<motion::Frame> CoreFrames(const std::vector<v1::Frame>& frames) {
  std::vector<motion::Frame> out;
  for (const v1::Frame& frame : frames) out.push_back(wire::FrameFromProto(frame, 6, {})->frame);
  return out;
}

TEST(ResumingSession, ADrainedServerHandsTheSessionToTheNextReplica) {
  for (const auto& [method, lag_ms] :
       std::vector<std::pair<std::string, int>>{{"default", 200}, {"tkf_g-de_tkf", 0}}) {
    SCOPED_TRACE(method);
    std::unique_ptr<testing::TestServer> first = StartServer();
    std::unique_ptr<testing::TestServer> second = StartServer();
    ASSERT_TRUE(first && second);
    ConnectionOptions connection;
    connection.server = first->address() + "," + second->address();
    const SessionOptions options = Method(method, lag_ms);
    const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 1.5, 30.0, 6);
    const std::vector<motion::Frame> core = CoreFrames(frames);
    Delivered delivered;
    absl::StatusOr<std::unique_ptr<ResumingSession>> session =
        ResumingSession::Open(connection, {}, options, Collect(delivered));
    ASSERT_THAT(session, IsOk());
    for (size_t k = 0; k < core.size(); ++k) {
      if (k == 20) first->server().StartDrain();  // final checkpoint, then UNAVAILABLE
      ASSERT_THAT((*session)->Send(k + 1, core[k]), IsOk()) << k;
    }
    ASSERT_THAT((*session)->Close(), IsOk());
    EXPECT_EQ((*session)->reconnects(), 1);
    EXPECT_EQ((*session)->server(), second->address());
    ExpectSameAsUninterrupted(delivered, options, frames);
  }
}

TEST(ResumingSession, AStoppedServerIsReplacedAndADeadAddressIsSkipped) {
  std::unique_ptr<testing::TestServer> first = StartServer();
  std::unique_ptr<testing::TestServer> second = StartServer();
  ASSERT_TRUE(first && second);
  const std::string first_address = first->address();
  ConnectionOptions connection;
  // A port nobody listens on (the first server's, once it is gone) sits
  // between the live ones.
  connection.server = first_address + "," + first_address + "," + second->address();
  FailoverOptions failover;
  failover.connect_timeout_s = 0.5;
  const SessionOptions options = Method("tkf", 0);
  const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 1.5, 30.0, 7);
  const std::vector<motion::Frame> core = CoreFrames(frames);
  Delivered delivered;
  absl::StatusOr<std::unique_ptr<ResumingSession>> session =
      ResumingSession::Open(connection, failover, options, Collect(delivered));
  ASSERT_THAT(session, IsOk());
  for (size_t k = 0; k < core.size(); ++k) {
    if (k == 17) first.reset();  // drain with no grace, server gone, port closed
    ASSERT_THAT((*session)->Send(k + 1, core[k]), IsOk()) << k;
  }
  ASSERT_THAT((*session)->Close(), IsOk());
  EXPECT_GE((*session)->reconnects(), 1);
  EXPECT_EQ((*session)->server(), second->address());
  ExpectSameAsUninterrupted(delivered, options, frames);
}

TEST(ResumingSession, KeepsOnlyTheFramesAfterTheLastCheckpoint) {
  std::unique_ptr<testing::TestServer> server = StartServer();
  ASSERT_TRUE(server);
  ConnectionOptions connection;
  connection.server = server->address();
  const SessionOptions options = Method("kf", 0);  // a checkpoint every 6 frames
  const std::vector<motion::Frame> core = CoreFrames(testing::WalkFrames("lower6", 1.0, 30.0, 2));
  Delivered delivered;
  absl::StatusOr<std::unique_ptr<ResumingSession>> session =
      ResumingSession::Open(connection, {}, options, Collect(delivered));
  ASSERT_THAT(session, IsOk());
  for (size_t k = 0; k < core.size(); ++k) ASSERT_THAT((*session)->Send(k + 1, core[k]), IsOk());
  ASSERT_THAT((*session)->Close(), IsOk());
  // 30 frames: checkpoints after 6, 12, ..., 30; none kept at the end.
  EXPECT_EQ((*session)->kept_frames(), 0u);
  absl::MutexLock lock(&delivered.mutex);
  EXPECT_EQ(delivered.checkpoints, 5);
}

TEST(FailoverOptions, SplitsServerListsAndValidates) {
  EXPECT_EQ(SplitServers("a:1, b:2,,c:3"), (std::vector<std::string>{"a:1", "b:2", "c:3"}));
  FailoverOptions bad;
  bad.max_attempts = 0;
  EXPECT_FALSE(bad.Validate().ok());
  bad = {};
  bad.jitter = 1.5;
  EXPECT_FALSE(bad.Validate().ok());
  bad = {};
  bad.open_timeout_s = -1.0;
  EXPECT_FALSE(bad.Validate().ok());
  EXPECT_TRUE(FailoverOptions{}.Validate().ok());
  EXPECT_TRUE(IsRetryable(absl::StatusCode::kUnavailable));
  EXPECT_FALSE(IsRetryable(absl::StatusCode::kInvalidArgument));
}

TEST(ResumingSession, OpenTimeoutBoundsEveryAttemptAndSaysWhatWasTried) {
  // Nobody listens on ports 1 and 2; 20 attempts of 2 s would take 40 s, the
  // open timeout ends them after 0.5 s with one message for both servers.
  ConnectionOptions connection;
  connection.server = "127.0.0.1:1,127.0.0.1:2";
  FailoverOptions failover;
  failover.open_timeout_s = 0.5;
  absl::StatusOr<std::unique_ptr<ResumingSession>> session =
      ResumingSession::Open(connection, failover, SessionOptions{}, nullptr);
  ASSERT_FALSE(session.ok());
  EXPECT_EQ(session.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(session.status().message(),
            "cannot connect to mocap-refine-server at 127.0.0.1:1, 127.0.0.1:2 within 0.5 s "
            "(plaintext): check that the server is running there and listening on that port, "
            "and whether it expects TLS");
}

TEST(ConnectionOptions, ServerNeedsAPortInRange) {
  EXPECT_TRUE(CheckServerAddress("127.0.0.1:50051").ok());
  EXPECT_TRUE(CheckServerAddress("[::1]:1").ok());
  EXPECT_TRUE(CheckServerAddress("unix:/tmp/socket").ok());  // gRPC's to judge
  EXPECT_TRUE(CheckServerAddress("dns:///example.org:443").ok());
  EXPECT_EQ(CheckServerAddress("127.0.0.1:99999").message(),
            "server '127.0.0.1:99999': port 99999 is outside 1-65535");
  EXPECT_FALSE(CheckServerAddress("127.0.0.1:0").ok());
  EXPECT_FALSE(CheckServerAddress("127.0.0.1:65536").ok());
  EXPECT_FALSE(CheckServerAddress("127.0.0.1:").ok());
  EXPECT_FALSE(CheckServerAddress("localhost").ok());
  EXPECT_FALSE(CheckServerAddress("").ok());
  ConnectionOptions options;
  options.server = "127.0.0.1:70000";
  EXPECT_EQ(options.Validate().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace mocap::client
