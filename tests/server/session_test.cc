// Session: the session logic on its own, no sockets, no threads.
#include "server/session.h"

#include <limits>
#include <string>
#include <vector>

#include "core/pipeline/refiner.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/checkpoint_state.h"
#include "tests/server/test_server.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::server {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

v1::RefineRequest Open(const std::string& skeleton, const std::string& method, int lag_ms = 0,
                       uint32_t checkpoint_interval = 0) {
  pipeline::Options options;
  const pipeline::MethodChoice choice = *pipeline::ParseMethodName(method);
  options.method = choice.method;
  options.bone_lengths = choice.bone_lengths;
  options.lag_ms = lag_ms;
  v1::RefineRequest request;
  *request.mutable_open() = wire::SessionOpenToProto(skeleton, options, checkpoint_interval);
  return request;
}

v1::RefineRequest Request(const v1::Frame& frame) {
  v1::RefineRequest request;
  *request.mutable_frame() = frame;
  return request;
}

Session MakeSession() {
  Session::Options options;
  options.session_id = "unit-1";
  options.inbox_capacity = 16;
  return Session(options);
}

TEST(Session, OpensOnceAndDescribesTheSession) {
  Session session = MakeSession();
  std::vector<v1::RefineResponse> out;
  ASSERT_THAT(session.Handle(Open("lower6", "tkf"), 0, out), IsOk());
  ASSERT_EQ(out.size(), 1u);
  ASSERT_TRUE(out[0].has_opened());
  const v1::SessionOpened& opened = out[0].opened();
  EXPECT_EQ(opened.session_id(), "unit-1");
  EXPECT_EQ(opened.skeleton().name(), "lower6");
  EXPECT_EQ(opened.skeleton().joint_names(0), "LeftHip");
  EXPECT_EQ(opened.skeleton().parents(0), -1);  // root
  EXPECT_EQ(opened.skeleton().bones_size(), 5);
  EXPECT_EQ(opened.method(), v1::METHOD_TKF);
  EXPECT_EQ(opened.inbox_capacity(), 16u);
  EXPECT_TRUE(session.is_open());
  EXPECT_THAT(session.Handle(Open("lower6", "tkf"), 0, out),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("already open")));
}

TEST(Session, AFrameBeforeOpenIsAFailedPrecondition) {
  Session session = MakeSession();
  std::vector<v1::RefineResponse> out;
  FrameOutcome outcome = FrameOutcome::kRefined;
  const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 0.1, 30.0, 1);
  EXPECT_THAT(session.Handle(Request(frames[0]), 0, out, &outcome),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("frame 1")));
  EXPECT_EQ(outcome, FrameOutcome::kRejected);
  EXPECT_TRUE(out.empty());
}

TEST(Session, IgnoresDuplicateAndOlderSequences) {
  Session session = MakeSession();
  std::vector<v1::RefineResponse> out;
  ASSERT_THAT(session.Handle(Open("lower6", "kf"), 0, out), IsOk());
  const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 0.2, 30.0, 2);
  FrameOutcome outcome = FrameOutcome::kRejected;
  for (int k : {0, 1, 2, 2, 0, 3}) {
    ASSERT_THAT(session.Handle(Request(frames[k]), 0, out, &outcome), IsOk());
  }
  EXPECT_EQ(outcome, FrameOutcome::kRefined);  // the last one, frame 4
  const std::vector<v1::RefinedFrame> results = testing::Results(out);
  ASSERT_EQ(results.size(), 4u);
  for (size_t k = 0; k < 4; ++k) EXPECT_EQ(results[k].sequence(), k + 1);
  EXPECT_EQ(session.summary().frames_received(), 6u);
  EXPECT_EQ(session.summary().duplicates_ignored(), 2u);
  // The results are the Refiner's for frames 1..4 only.
  const std::vector<v1::RefinedFrame> expected = testing::ReferenceResults(
      Open("lower6", "kf").open(), {frames[0], frames[1], frames[2], frames[3]}, {});
  for (size_t k = 0; k < 4; ++k) EXPECT_TRUE(testing::SameRefinedValues(results[k], expected[k]));
}

TEST(Session, LaggedResultsKeepTheirOwnInputReportsAndEndFlushesTheRest) {
  Session session = MakeSession();
  std::vector<v1::RefineResponse> out;
  // 100 ms at 30 Hz: the smoother holds a few frames back.
  ASSERT_THAT(session.Handle(Open("lower6", "kf", /*lag_ms=*/100), 0, out), IsOk());
  std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 0.4, 30.0, 3);  // 12 frames
  frames[4].set_positions_m(0, std::numeric_limits<float>::quiet_NaN());        // frame 5
  frames[6].set_capture_time_us(frames[5].capture_time_us());  // frame 7: time stands
  for (const v1::Frame& frame : frames)
    ASSERT_THAT(session.Handle(Request(frame), 42, out), IsOk());
  const size_t before_end = testing::Results(out).size();
  EXPECT_LT(before_end, frames.size());  // some results are still held by the lag
  session.End(out);
  ASSERT_TRUE(out.back().has_summary());
  const std::vector<v1::RefinedFrame> results = testing::Results(out);
  const std::vector<v1::RefinedFrame> expected =
      testing::ReferenceResults(Open("lower6", "kf", 100).open(), frames, {});
  ASSERT_EQ(results.size(), expected.size());
  for (size_t k = 0; k < results.size(); ++k) {
    EXPECT_TRUE(testing::SameRefinedValues(results[k], expected[k]));
    EXPECT_EQ(results[k].input().nonfinite_joints(), results[k].sequence() == 5 ? 1u : 0u);
    EXPECT_EQ(results[k].input().time_not_increasing(), results[k].sequence() == 7);
    EXPECT_EQ(results[k].timing().queue_us(), 42);
  }
  EXPECT_EQ(out.back().summary().frames_refined(), frames.size());
}

TEST(Session, ChecksInEveryNFramesAndOnRequest) {
  Session session = MakeSession();
  std::vector<v1::RefineResponse> out;
  session.AppendCheckpoint(out);
  EXPECT_TRUE(out.empty());  // nothing to check in before open
  ASSERT_THAT(session.Handle(Open("lower6", "tkf", 0, /*checkpoint_interval=*/4), 0, out), IsOk());
  const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 0.3, 30.0, 4);  // 9 frames
  for (const v1::Frame& frame : frames) ASSERT_THAT(session.Handle(Request(frame), 0, out), IsOk());
  session.AppendCheckpoint(out);  // as on drain
  std::vector<uint64_t> checkpoints;
  for (const v1::RefineResponse& response : out) {
    if (!response.has_checkpoint()) continue;
    checkpoints.push_back(response.checkpoint().last_sequence());
    absl::StatusOr<CheckpointState> state = DecodeCheckpointState(response.checkpoint().state());
    ASSERT_THAT(state.status(), IsOk());
    EXPECT_EQ(state->last_sequence, response.checkpoint().last_sequence());
    EXPECT_EQ(state->frames_pushed, static_cast<int64_t>(state->last_sequence));  // sequences 1..K
    EXPECT_EQ(state->method_name, "tkf");
  }
  EXPECT_EQ(checkpoints, (std::vector<uint64_t>{4, 8, 9}));
  EXPECT_EQ(session.summary().checkpoints_sent(), 3u);
}

}  // namespace
}  // namespace mocap::server
