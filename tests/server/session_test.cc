// Session: the session logic on its own, no sockets, no threads.
#include "server/session.h"

#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/pipeline/refiner.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/checkpoint_state.h"
#include "tests/server/test_server.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::server {
namespace {

using ::mocap::testing::FrameRequest;
using ::mocap::testing::IsOk;
using ::mocap::testing::OpenRequest;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

Session MakeSession() {
  Session::Options options;
  options.session_id = "unit-1";
  options.inbox_capacity = 16;
  return Session(options);
}

TEST(Session, OpensOnceAndDescribesTheSession) {
  Session session = MakeSession();
  std::vector<v1::RefineResponse> out;
  ASSERT_THAT(session.Handle(OpenRequest("lower6", "tkf"), 0, out), IsOk());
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
  EXPECT_THAT(session.Handle(OpenRequest("lower6", "tkf"), 0, out),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("already open")));
}

TEST(Session, AFrameBeforeOpenIsAFailedPrecondition) {
  Session session = MakeSession();
  std::vector<v1::RefineResponse> out;
  FrameOutcome outcome = FrameOutcome::kRefined;
  const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 0.1, 30.0, 1);
  EXPECT_THAT(session.Handle(FrameRequest(frames[0]), 0, out, &outcome),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("frame 1")));
  EXPECT_EQ(outcome, FrameOutcome::kRejected);
  EXPECT_TRUE(out.empty());
}

TEST(Session, IgnoresDuplicateAndOlderSequences) {
  Session session = MakeSession();
  std::vector<v1::RefineResponse> out;
  ASSERT_THAT(session.Handle(OpenRequest("lower6", "kf"), 0, out), IsOk());
  const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 0.2, 30.0, 2);
  FrameOutcome outcome = FrameOutcome::kRejected;
  for (int k : {0, 1, 2, 2, 0, 3}) {
    ASSERT_THAT(session.Handle(FrameRequest(frames[k]), 0, out, &outcome), IsOk());
  }
  EXPECT_EQ(outcome, FrameOutcome::kRefined);  // the last one, frame 4
  const std::vector<v1::RefinedFrame> results = testing::Results(out);
  ASSERT_EQ(results.size(), 4u);
  for (size_t k = 0; k < 4; ++k) EXPECT_EQ(results[k].sequence(), k + 1);
  EXPECT_EQ(session.summary().frames_received(), 6u);
  EXPECT_EQ(session.summary().duplicates_ignored(), 2u);
  // The results are the Refiner's for frames 1..4 only.
  const std::vector<v1::RefinedFrame> expected = testing::ReferenceResults(
      OpenRequest("lower6", "kf").open(), {frames[0], frames[1], frames[2], frames[3]}, {});
  for (size_t k = 0; k < 4; ++k) EXPECT_TRUE(testing::SameRefinedValues(results[k], expected[k]));
}

TEST(Session, LaggedResultsKeepTheirOwnInputReportsAndEndFlushesTheRest) {
  Session session = MakeSession();
  std::vector<v1::RefineResponse> out;
  // 100 ms at 30 Hz: the smoother holds a few frames back.
  ASSERT_THAT(session.Handle(OpenRequest("lower6", "kf", /*lag_ms=*/100), 0, out), IsOk());
  std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 0.4, 30.0, 3);  // 12 frames
  frames[4].set_positions_m(0, std::numeric_limits<float>::quiet_NaN());        // frame 5
  frames[6].set_capture_time_us(frames[5].capture_time_us());  // frame 7: time stands
  for (const v1::Frame& frame : frames)
    ASSERT_THAT(session.Handle(FrameRequest(frame), 42, out), IsOk());
  const size_t before_end = testing::Results(out).size();
  EXPECT_LT(before_end, frames.size());  // some results are still held by the lag
  session.End(out);
  ASSERT_TRUE(out.back().has_summary());
  const std::vector<v1::RefinedFrame> results = testing::Results(out);
  const std::vector<v1::RefinedFrame> expected =
      testing::ReferenceResults(OpenRequest("lower6", "kf", 100).open(), frames, {});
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
  ASSERT_THAT(session.Handle(OpenRequest("lower6", "tkf", 0, /*checkpoint_interval=*/4), 0, out),
              IsOk());
  const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 0.3, 30.0, 4);  // 9 frames
  for (const v1::Frame& frame : frames)
    ASSERT_THAT(session.Handle(FrameRequest(frame), 0, out), IsOk());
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

// The RefinedFrame without its timing (wall-clock durations), as bytes.
std::string WithoutTiming(v1::RefinedFrame frame) {
  frame.clear_timing();
  return frame.SerializeAsString();
}

// A session interrupted after `cut` frames and resumed, in a new Session,
// from its last checkpoint, with every frame resent from the first: the
// results, deduplicated by sequence as a client does, are those of the
// uninterrupted session, byte for byte (timing aside), input problems of
// frames held in the lag window included.
void ExpectResumeIsSeamless(const std::string& method, int lag_ms, size_t cut) {
  SCOPED_TRACE(method + " lag " + std::to_string(lag_ms) + " cut " + std::to_string(cut));
  std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 1.2, 30.0, 4);  // 36 frames
  frames[cut - 2].set_positions_m(0, std::numeric_limits<float>::quiet_NaN());
  frames[cut - 1].set_capture_time_us(frames[cut - 2].capture_time_us());

  std::vector<v1::RefineResponse> whole;
  {
    Session session = MakeSession();
    ASSERT_THAT(session.Handle(OpenRequest("lower6", method, lag_ms), 0, whole), IsOk());
    for (const v1::Frame& frame : frames)
      ASSERT_THAT(session.Handle(FrameRequest(frame), 0, whole), IsOk());
    session.End(whole);
  }
  std::vector<v1::RefineResponse> first;
  std::string checkpoint;
  uint64_t checkpoint_sequence = 0;
  {
    Session session = MakeSession();
    ASSERT_THAT(
        session.Handle(OpenRequest("lower6", method, lag_ms, /*checkpoint_interval=*/5), 0, first),
        IsOk());
    for (size_t k = 0; k < cut; ++k)
      ASSERT_THAT(session.Handle(FrameRequest(frames[k]), 0, first), IsOk());
    for (const v1::RefineResponse& response : first) {
      if (!response.has_checkpoint()) continue;
      checkpoint = response.checkpoint().state();
      checkpoint_sequence = response.checkpoint().last_sequence();
    }
  }  // the session dies here without End
  ASSERT_FALSE(checkpoint.empty());
  v1::RefineRequest resume = OpenRequest("lower6", method, lag_ms);
  resume.mutable_open()->set_resume_checkpoint(checkpoint);
  std::vector<v1::RefineResponse> second;
  Session session = MakeSession();
  ASSERT_THAT(session.Handle(resume, 0, second), IsOk());
  for (const v1::Frame& frame : frames) {
    FrameOutcome outcome = FrameOutcome::kRejected;
    ASSERT_THAT(session.Handle(FrameRequest(frame), 0, second, &outcome), IsOk());
    EXPECT_EQ(outcome, frame.sequence() <= checkpoint_sequence ? FrameOutcome::kDuplicate
                                                               : FrameOutcome::kRefined);
  }
  session.End(second);
  EXPECT_EQ(second.back().summary().duplicates_ignored(), checkpoint_sequence);

  std::vector<std::string> expected, actual;
  for (const v1::RefinedFrame& result : testing::Results(whole))
    expected.push_back(WithoutTiming(result));
  uint64_t written = 0;
  for (const std::vector<v1::RefineResponse>* part : {&first, &second}) {
    for (const v1::RefinedFrame& result : testing::Results(*part)) {
      if (result.sequence() <= written) continue;
      written = result.sequence();
      actual.push_back(WithoutTiming(result));
    }
  }
  ASSERT_EQ(actual.size(), expected.size());
  for (size_t k = 0; k < expected.size(); ++k) EXPECT_EQ(actual[k], expected[k]) << "result " << k;
}

TEST(Session, ResumesFromACheckpointWithResultsIdenticalToAnUninterruptedRun) {
  ExpectResumeIsSeamless("kf", 0, 13);
  ExpectResumeIsSeamless("default", 200, 23);
  ExpectResumeIsSeamless("tkf_g-de_tkf", 0, 18);
  ExpectResumeIsSeamless("tkf_u-de_tkf", 0, 34);
  ExpectResumeIsSeamless("one_euro", 0, 9);
}

TEST(Session, RefusesAForeignOrCorruptedResumeCheckpoint) {
  std::vector<v1::RefineResponse> out;
  Session session = MakeSession();
  ASSERT_THAT(session.Handle(OpenRequest("lower6", "tkf", 0, 4), 0, out), IsOk());
  for (const v1::Frame& frame : testing::WalkFrames("lower6", 0.2, 30.0, 2))
    ASSERT_THAT(session.Handle(FrameRequest(frame), 0, out), IsOk());
  session.AppendCheckpoint(out);  // as on drain
  ASSERT_TRUE(out.back().has_checkpoint());
  const std::string checkpoint = out.back().checkpoint().state();
  auto open_with = [&](const std::string& skeleton, const std::string& method, int lag_ms,
                       const std::string& bytes) {
    v1::RefineRequest request = OpenRequest(skeleton, method, lag_ms);
    request.mutable_open()->set_resume_checkpoint(bytes);
    std::vector<v1::RefineResponse> ignored;
    Session fresh = MakeSession();
    return fresh.Handle(request, 0, ignored);
  };
  EXPECT_THAT(open_with("lower6", "tkf", 0, checkpoint), IsOk());
  EXPECT_THAT(open_with("cmu21", "tkf", 0, checkpoint),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("made for skeleton")));
  EXPECT_THAT(open_with("lower6", "kf", 0, checkpoint),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("made for skeleton")));
  EXPECT_THAT(open_with("lower6", "tkf", 100, checkpoint),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("another")));
  for (size_t i = 0; i < checkpoint.size(); i += 7) {
    std::string corrupted = checkpoint;
    corrupted[i] = static_cast<char>(corrupted[i] ^ 0x10);
    EXPECT_THAT(open_with("lower6", "tkf", 0, corrupted),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("resume_checkpoint")))
        << i;
  }
}

// WorstCaseCheckpointBytes bounds every checkpoint a session really makes:
// the window filled, inputs with problems pending, counters grown. Printed
// for docs/reliability.md ("Limits").
TEST(Session, EveryCheckpointFitsTheWorstCaseBound) {
  for (const auto& [skeleton, lag_ms] : std::vector<std::pair<std::string, int>>{
           {"lower6", 0}, {"cmu21", 0}, {"cmu21", 1000}, {"cmu21", 5000}}) {
    SCOPED_TRACE(absl::StrCat(skeleton, " lag ", lag_ms));
    Session session = MakeSession();
    std::vector<v1::RefineResponse> out;
    ASSERT_THAT(
        session.Handle(OpenRequest(skeleton, "default", lag_ms, /*checkpoint_interval=*/7), 0, out),
        IsOk());
    const int64_t bound = session.WorstCaseCheckpointBytes();
    std::printf("%s, default, lag %d ms at 30 Hz: worst-case checkpoint %lld bytes\n",
                skeleton.c_str(), lag_ms, static_cast<long long>(bound));
    int checkpoints = 0;
    for (v1::Frame frame : testing::WalkFrames(skeleton, 3.0, 30.0, 4)) {
      frame.set_capture_time_us(frame.capture_time_us() / 2);  // some times repeat: problems
      out.clear();
      ASSERT_THAT(session.Handle(FrameRequest(frame), 0, out), IsOk());
      for (const v1::RefineResponse& response : out) {
        if (!response.has_checkpoint()) continue;
        ++checkpoints;
        EXPECT_LE(static_cast<int64_t>(response.ByteSizeLong()), bound);
      }
    }
    EXPECT_EQ(checkpoints, 90 / 7);
  }
}

// A set-up whose worst-case checkpoint exceeds the limit is refused at open,
// naming the limit; so is an interval that costs too many bytes per frame.
TEST(Session, RefusesSetUpsWhoseCheckpointsWouldNotFit) {
  Session::Options options;
  options.max_checkpoint_bytes = 1 << 20;
  options.max_checkpoint_bytes_per_frame = 16 << 10;
  std::vector<v1::RefineResponse> out;
  {
    Session session(options);
    v1::RefineRequest open = OpenRequest("cmu21", "default", 5000);
    open.mutable_open()->set_nominal_rate_hz(120.0);
    EXPECT_THAT(session.Handle(open, 0, out),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("--max_message_bytes")));
    EXPECT_FALSE(session.is_open());
  }
  {
    Session session(options);
    EXPECT_THAT(
        session.Handle(OpenRequest("cmu21", "default", 0, /*checkpoint_interval=*/1), 0, out),
        StatusIs(absl::StatusCode::kInvalidArgument,
                 HasSubstr("--max_checkpoint_bytes_per_frame")));
  }
  Session session(options);
  EXPECT_THAT(
      session.Handle(OpenRequest("cmu21", "default", 0, /*checkpoint_interval=*/30), 0, out),
      IsOk());
}

// A cheap method is refined inline only with a fixed-lag window of at most
// kMaxInlineLagFrames (10) frames: at 30 Hz (SessionOpenToProto's nominal
// rate) 333 ms is round(9.99) = 10 frames, 367 ms is 11. A DE method never
// is. The session reports its rate for the frame-rate bound.
TEST(Session, OnlyCheapMethodsWithShortLagWindowsAreCheap) {
  std::vector<v1::RefineResponse> out;
  struct Case {
    const char* method;
    int lag_ms;
    bool cheap;
  };
  for (const Case& c :
       {Case{"default", 0, true}, Case{"default", 333, true}, Case{"default", 367, false},
        Case{"kf", 4800, false}, Case{"tkf_u-de_tkf", 0, false}}) {
    Session session = MakeSession();
    ASSERT_THAT(session.Handle(OpenRequest("lower6", c.method, c.lag_ms), 0, out), IsOk());
    EXPECT_EQ(session.cheap(), c.cheap) << c.method << " " << c.lag_ms;
    EXPECT_EQ(session.nominal_rate_hz(), 30.0);
  }
  // An unknown rate (0) is the 30 Hz the refiner assumes, for the bound too.
  v1::RefineRequest unknown = OpenRequest("lower6", "kf");
  unknown.mutable_open()->set_nominal_rate_hz(0.0);
  Session session = MakeSession();
  ASSERT_THAT(session.Handle(unknown, 0, out), IsOk());
  EXPECT_EQ(session.nominal_rate_hz(), 30.0);
  EXPECT_EQ(MakeSession().nominal_rate_hz(), 0.0);  // not open: no bound
}

// The memory budget: a session reserves its SessionCharge at open and gives
// it back when destroyed; one that would exceed it is RESOURCE_EXHAUSTED.
TEST(Session, ReservesItsChargeFromTheMemoryBudgetAtOpen) {
  Session::Options options;
  options.inbox_bytes = 1000;
  options.outbox_bytes = 2000;
  options.http2_stream_window_bytes = 500;
  std::vector<v1::RefineResponse> out;
  int64_t charge = 0;
  {
    Session probe(options);
    ASSERT_THAT(probe.Handle(OpenRequest("lower6", "kf"), 0, out), IsOk());
    charge = SessionCharge(probe.WorstCaseCheckpointBytes(), 1000, 2000, 500);
  }
  SessionMemoryBudget budget(2 * charge + charge / 2);
  options.memory_budget = &budget;
  {
    Session first(options);
    Session second(options);
    ASSERT_THAT(first.Handle(OpenRequest("lower6", "kf"), 0, out), IsOk());
    ASSERT_THAT(second.Handle(OpenRequest("lower6", "kf"), 0, out), IsOk());
    EXPECT_EQ(first.reserved_memory_bytes(), charge);
    EXPECT_EQ(budget.reserved_bytes(), 2 * charge);
    Session third(options);
    EXPECT_THAT(
        third.Handle(OpenRequest("lower6", "kf"), 0, out),
        StatusIs(absl::StatusCode::kResourceExhausted, HasSubstr("--session_memory_budget_bytes")));
    EXPECT_FALSE(third.is_open());
    EXPECT_EQ(budget.reserved_bytes(), 2 * charge);
  }
  EXPECT_EQ(budget.reserved_bytes(), 0);
}

}  // namespace
}  // namespace mocap::server
