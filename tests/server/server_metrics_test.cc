#include "server/server_metrics.h"

#include <string>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocap::server {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(ServerMetrics, CountsSessionsFramesAndRejectionsWithFixedLabels) {
  ServerMetrics metrics;
  metrics.SessionStarted();
  metrics.SessionStarted();
  metrics.SessionFinished(absl::OkStatus());
  metrics.FrameHandled(FrameOutcome::kRefined, absl::Microseconds(300));
  metrics.FrameHandled(FrameOutcome::kRefined, absl::Microseconds(300));
  metrics.FrameHandled(FrameOutcome::kDuplicate, absl::ZeroDuration());
  metrics.Rejected(Rejection::kMaxSessions);
  metrics.InboxChanged(+3);
  metrics.InboxChanged(-1);
  metrics.ResultWritten(absl::Milliseconds(1));
  const std::string text = metrics.Scrape();
  // Values follow from the calls above: 2 started - 1 finished = 1 active, ...
  EXPECT_THAT(text, HasSubstr("mocap_active_sessions 1"));
  EXPECT_THAT(text, HasSubstr("mocap_sessions_total{outcome=\"ok\"} 1"));
  EXPECT_THAT(text, HasSubstr("mocap_frames_total{result=\"refined\"} 2"));
  EXPECT_THAT(text, HasSubstr("mocap_frames_total{result=\"duplicate\"} 1"));
  EXPECT_THAT(text, HasSubstr("mocap_frames_total{result=\"rejected\"} 0"));
  EXPECT_THAT(text, HasSubstr("mocap_rejections_total{reason=\"max_sessions\"} 1"));
  EXPECT_THAT(text, HasSubstr("mocap_inbox_frames 2"));
  EXPECT_THAT(text, HasSubstr("mocap_frame_processing_seconds_count 2"));
  EXPECT_THAT(text, HasSubstr("mocap_frame_end_to_end_seconds_count 1"));
  // Only refined frames are timed; 300 µs lies in the bucket (0.2 ms, 0.4 ms].
  EXPECT_THAT(text, HasSubstr("mocap_frame_processing_seconds_bucket{le=\"0.0002\"} 0"));
  EXPECT_THAT(text, HasSubstr("mocap_frame_processing_seconds_bucket{le=\"0.0004\"} 2"));
}

TEST(ServerMetrics, LabelsSessionOutcomesByStatusCodeName) {
  ServerMetrics metrics;
  metrics.SessionStarted();
  metrics.SessionFinished(absl::InvalidArgumentError("frame 3: ..."));
  const std::string text = metrics.Scrape();
  EXPECT_THAT(text, HasSubstr("mocap_sessions_total{outcome=\"invalid_argument\"} 1"));
  EXPECT_THAT(text, Not(HasSubstr("frame 3")));  // messages never become labels
}

}  // namespace
}  // namespace mocap::server
