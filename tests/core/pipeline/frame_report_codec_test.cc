// Encode / Decode of FrameReport: every field round-trips (extreme values
// included) and every truncation is refused.
#include "core/pipeline/frame_report_codec.h"

#include <limits>

#include "gtest/gtest.h"
#include "tests/testing/codec_round_trip.h"

namespace mocap::pipeline {
namespace {

TEST(FrameReportCodec, RoundTripsEveryField) {
  FrameReport report;
  report.missing_joints = 3;
  report.coasting_joints = std::numeric_limits<int>::max();
  report.censored_axes = -1;  // passed through as it is, not checked
  report.optimiser_generations = 40;
  report.optimiser_evaluations = 2000;
  report.bone_error_m = 0.0125;
  EXPECT_TRUE(testing::CodecRoundTrips(report, FrameReport{}));
  EXPECT_TRUE(testing::CodecRoundTrips(FrameReport{}, FrameReport{}));
  base::ByteWriter out;
  Encode(report, out);
  EXPECT_EQ(out.bytes().size(), 5u * 4u + 8u);  // five i32 and one f64
}

}  // namespace
}  // namespace mocap::pipeline
