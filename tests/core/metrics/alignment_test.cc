#include "core/metrics/alignment.h"

#include <cmath>
#include <string>

#include "Eigen/Geometry"
#include "core/io/recording_spec.h"
#include "core/skeleton/builtin.h"
#include "core/synth/walk.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"
#include "tests/testing/shared_data.h"

namespace mocap::metrics {
namespace {

using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

motion::Recording Walk(double rate_hz, double seconds) {
  synth::WalkOptions walk;
  walk.skeleton = "cmu21";
  walk.rate_hz = rate_hz;
  walk.duration_s = seconds;
  return *synth::Walk(walk);
}

// `reference` sampled at t0 + k / rate + lag by linear interpolation of its
// frames, then moved by a rigid transform: what a second system with its own
// clock and axes would have recorded.
motion::Recording Resample(const motion::Recording& reference, double rate_hz, double lag_s,
                           int frames, const RigidTransform& transform) {
  motion::Recording out;
  out.skeleton = reference.skeleton;
  out.nominal_rate_hz = 30.0;
  out.source = "resampled";
  const double t0 = reference.frames.front().capture_time_s();
  const double step = 1.0 / reference.nominal_rate_hz;
  for (int k = 0; k < frames; ++k) {
    const double tau = t0 + k / rate_hz + lag_s;
    const double position = (tau - t0) / step;
    const int a = static_cast<int>(std::floor(position));
    const double w = position - a;
    motion::Frame frame = reference.frames[a];
    frame.positions_m =
        (1 - w) * reference.frames[a].positions_m + w * reference.frames[a + 1].positions_m;
    for (int j = 0; j < frame.joint_count(); ++j) {
      frame.positions_m.col(j) = transform.Apply(frame.positions_m.col(j));
    }
    frame.capture_time_us = motion::UniformTimeUs(k, 30.0);  // the nominal k/30 s of a file
    out.frames.push_back(frame);
  }
  return out;
}

RigidTransform Turn(double angle_rad, const Eigen::Vector3d& axis, const Eigen::Vector3d& shift) {
  RigidTransform t;
  t.rotation = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  t.translation_m = shift;
  return t;
}

TEST(FitRigidTransform, RecoversAKnownRotationAndTranslation) {
  // Points moved by a known transform: (K1) gives it back exactly.
  const RigidTransform truth = Turn(0.7, {1, 2, 3}, {0.5, -1.0, 2.0});
  Eigen::Matrix3Xd from(3, 5);
  from << 0, 1, 0, 0, 1,  //
      0, 0, 1, 0, 1,      //
      0, 0, 0, 1, 1;
  Eigen::Matrix3Xd to(3, 5);
  for (int i = 0; i < 5; ++i) to.col(i) = truth.Apply(from.col(i));
  absl::StatusOr<RigidTransform> fitted = FitRigidTransform(from, to);
  ASSERT_TRUE(fitted.ok()) << fitted.status();
  EXPECT_TRUE(mocap::testing::MatricesNear(fitted->rotation, truth.rotation, 1e-12));
  EXPECT_TRUE(mocap::testing::MatricesNear(fitted->translation_m, truth.translation_m, 1e-12));
}

TEST(FitRigidTransform, NeverReflects) {
  // A mirror image has no rotation onto it; the fit stays a rotation (det +1).
  Eigen::Matrix3Xd from(3, 4);
  from << 0, 1, 0, 0,  //
      0, 0, 1, 0,      //
      0, 0, 0, 1;
  Eigen::Matrix3Xd mirrored = from;
  mirrored.row(0) *= -1.0;
  absl::StatusOr<RigidTransform> fitted = FitRigidTransform(from, mirrored);
  ASSERT_TRUE(fitted.ok());
  EXPECT_NEAR(fitted->rotation.determinant(), 1.0, 1e-12);
}

TEST(FitRigidTransform, RefusesTooFewPairs) {
  EXPECT_THAT(
      FitRigidTransform(Eigen::Matrix3Xd::Zero(3, 2), Eigen::Matrix3Xd::Zero(3, 2)).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("3 point pairs")));
}

TEST(AlignToReference, FindsTheRateLagAndTransformOfAResampledCopy) {
  // A 100 Hz reference; the "sensor" saw it at 26 Hz from 0.4 s on, in other
  // axes. The search grid (0.25 Hz, 0.02 s; fine grid 0.05 Hz, 0.004 s)
  // contains the truth, so it must come back to within a fine step.
  const motion::Recording reference = Walk(100.0, 6.0);
  const RigidTransform axes = Turn(1.1, {0, 0, 1}, {0.3, 2.0, -0.5});
  const motion::Recording input = Resample(reference, 26.0, 0.4, 90, axes);
  absl::StatusOr<Alignment> aligned = AlignToReference(input, reference, {});
  ASSERT_TRUE(aligned.ok()) << aligned.status();
  EXPECT_NEAR(aligned->rate_hz, 26.0, 0.05 + 1e-9);
  EXPECT_NEAR(aligned->lag_s, 0.4, 0.004 + 1e-9);
  EXPECT_LT(aligned->residual_m, 0.005);
  EXPECT_EQ(aligned->overlap_frames, 90);
  EXPECT_EQ(static_cast<int>(aligned->joints.size()), reference.skeleton.joint_count());
  // The reference, moved onto the input, lies on it.
  const motion::Recording& on_input = aligned->reference_on_input;
  ASSERT_EQ(on_input.frame_count(), input.frame_count());
  EXPECT_TRUE(mocap::testing::MatricesNear(on_input.frames[40].positions_m,
                                           input.frames[40].positions_m, 0.01));
}

TEST(AlignToReference, PairsFramesOneToOneWithoutATimeSearch) {
  const motion::Recording reference = Walk(30.0, 2.0);
  AlignmentOptions options;
  options.time = TimeAlignment::kNone;
  options.rigid = false;
  absl::StatusOr<Alignment> aligned = AlignToReference(reference, reference, options);
  ASSERT_TRUE(aligned.ok()) << aligned.status();
  EXPECT_EQ(aligned->residual_m, 0.0);
  EXPECT_EQ(aligned->overlap_frames, reference.frame_count());
}

TEST(AlignToReference, MasksJointsTheReferenceLacks) {
  motion::Recording reference = Walk(30.0, 2.0);
  const int head = reference.skeleton.FindJoint("Head");
  for (motion::Frame& frame : reference.frames) frame.confidence[head] = 0.0;
  AlignmentOptions options;
  options.time = TimeAlignment::kTimestamps;
  absl::StatusOr<Alignment> aligned = AlignToReference(Walk(30.0, 2.0), reference, options);
  ASSERT_TRUE(aligned.ok()) << aligned.status();
  for (const motion::Frame& frame : aligned->reference_on_input.frames) {
    EXPECT_EQ(frame.confidence[head], 0.0);
    EXPECT_EQ(frame.confidence[0], 1.0);
  }
}

TEST(AlignToReference, NamesBothRecordingsWhenNoJointIsShared) {
  motion::Recording input = Walk(30.0, 1.0);
  input.source = "kinect.csv";
  synth::WalkOptions walk;
  walk.skeleton = "lower6";
  motion::Recording reference = *synth::Walk(walk);
  reference.source = "vicon.csv";
  EXPECT_THAT(AlignToReference(input, reference, {}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("kinect.csv and vicon.csv have no joint name in common")));
}

TEST(AlignToReference, NamesBothRecordingsWhenTheyDoNotOverlapInTime) {
  motion::Recording input = Walk(30.0, 1.0);
  input.source = "kinect.csv";
  motion::Recording reference = Walk(30.0, 1.0);
  reference.source = "vicon.csv";
  for (motion::Frame& frame : reference.frames) frame.capture_time_us += 60'000'000;
  AlignmentOptions options;
  options.time = TimeAlignment::kTimestamps;
  EXPECT_THAT(AlignToReference(input, reference, options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("kinect.csv and vicon.csv do not overlap in time")));
}

TEST(AlignToReference, ReproducesTheUiPrmdAlignmentOfTheDataReadme) {
  // ../shared/data/paired/ui-prmd/README.md fitted m01_s01_e02 at 31.00 Hz
  // (the top of its 15-31 Hz range), lag -0.03 s, 97 % of the Kinect frames
  // overlapping, 7.5 cm mean distance over its 12 limb joints after one
  // rigid transform. The search here uses every joint both files define (15,
  // the spine's three as well), so the distance may differ by a few mm.
  MOCAP_REQUIRE_SHARED_DATA(kinect, "paired/ui-prmd/m01_s01_e02_kinect.csv");
  MOCAP_REQUIRE_SHARED_DATA(vicon, "paired/ui-prmd/m01_s01_e02_vicon.csv");
  absl::StatusOr<motion::Recording> input = io::LoadRecording(kinect);
  absl::StatusOr<motion::Recording> reference = io::LoadRecording(vicon);
  ASSERT_TRUE(input.ok() && reference.ok());
  absl::StatusOr<Alignment> aligned = AlignToReference(*input, *reference, {});
  ASSERT_TRUE(aligned.ok()) << aligned.status();
  EXPECT_NEAR(aligned->rate_hz, 31.0, 0.25);
  EXPECT_NEAR(aligned->lag_s, -0.03, 0.02);
  EXPECT_NEAR(static_cast<double>(aligned->overlap_frames) / input->frame_count(), 0.97, 0.03);
  EXPECT_NEAR(aligned->mean_distance_m, 0.075, 0.01);
  EXPECT_EQ(aligned->joints.size(), 25u);  // same skeleton; the masks decide what counts
}

}  // namespace
}  // namespace mocap::metrics
