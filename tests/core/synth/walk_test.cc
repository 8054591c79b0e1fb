#include "core/synth/walk.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "Eigen/Geometry"
#include "core/motion/motion.h"
#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::synth {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

double Degrees(double radians) { return radians * 180.0 / kPi; }

motion::Recording MakeWalk(const WalkOptions& options) {
  absl::StatusOr<motion::Recording> walk = Walk(options);
  EXPECT_THAT(walk, IsOk());
  return walk.ok() ? *std::move(walk) : motion::Recording{};
}

int Joint(const motion::Recording& recording, const char* name) {
  const int joint = recording.skeleton.FindJoint(name);
  EXPECT_NE(joint, skeleton::kNoJoint) << name;
  return joint;
}

// Knee flexion as the unsigned three-point angle acos(u·w) of algorithms.md §5.2.
double KneeFlexionDeg(const motion::Positions& p, int hip, int knee, int ankle) {
  const Eigen::Vector3d u = (p.col(knee) - p.col(hip)).normalized();
  const Eigen::Vector3d w = (p.col(ankle) - p.col(knee)).normalized();
  return Degrees(std::acos(std::clamp(u.dot(w), -1.0, 1.0)));
}

// Times at which x(t) crosses its mean upwards, linearly interpolated.
std::vector<double> UpwardMeanCrossings(const motion::Recording& recording, int joint, int axis) {
  double mean = 0.0;
  for (const motion::Frame& frame : recording.frames) mean += frame.positions_m(axis, joint);
  mean /= recording.frame_count();
  std::vector<double> times;
  for (int k = 1; k < recording.frame_count(); ++k) {
    const double before = recording.frames[k - 1].positions_m(axis, joint) - mean;
    const double after = recording.frames[k].positions_m(axis, joint) - mean;
    if (before < 0.0 && after >= 0.0) {
      const double t0 = recording.frames[k - 1].capture_time_s();
      const double t1 = recording.frames[k].capture_time_s();
      times.push_back(t0 + (t1 - t0) * (-before) / (after - before));
    }
  }
  return times;
}

TEST(Walk, BoneLengthsAreConstantInEveryFrame) {
  for (const char* name : {"cmu21", "lower6"}) {
    WalkOptions options;
    options.skeleton = name;
    options.seed = 7;
    const motion::Recording walk = MakeWalk(options);
    absl::StatusOr<Eigen::VectorXd> expected = WalkBoneLengths(options);
    ASSERT_THAT(expected, IsOk());
    ASSERT_EQ(expected->size(), walk.skeleton.bone_count());
    for (const motion::Frame& frame : walk.frames) {
      ASSERT_TRUE(
          MatricesNear(motion::BoneLengths(walk.skeleton, frame.positions_m), *expected, 1e-9))
          << name << " at t = " << frame.capture_time_s();
    }
  }
}

TEST(Walk, LegBonesFollowWintersSegmentRatios) {
  // Expected: Winter's ratios thigh 0.245 H and shank 0.246 H (walk.h), with
  // the H the seed drew; hip joints 2·0.052 H apart on lower6's pelvis bone.
  WalkOptions options;
  options.skeleton = "lower6";
  options.seed = 3;
  absl::StatusOr<WalkParameters> parameters = DrawWalkParameters(options);
  ASSERT_THAT(parameters, IsOk());
  const double height_m = parameters->body_height_m;
  const motion::Recording walk = MakeWalk(options);
  const Eigen::VectorXd lengths = motion::BoneLengths(walk.skeleton, walk.frames[0].positions_m);
  for (int m = 0; m < walk.skeleton.bone_count(); ++m) {
    const std::string& bone = walk.skeleton.bones()[m].name;
    if (bone == "LeftHip-LeftKnee" || bone == "RightHip-RightKnee") {
      EXPECT_NEAR(lengths[m], 0.245 * height_m, 1e-12) << bone;
    } else if (bone == "LeftKnee-LeftAnkle" || bone == "RightKnee-RightAnkle") {
      EXPECT_NEAR(lengths[m], 0.246 * height_m, 1e-12) << bone;
    } else {
      EXPECT_EQ(bone, "LeftHip-RightHip");
      EXPECT_NEAR(lengths[m], 0.104 * height_m, 1e-12) << bone;
    }
  }
}

TEST(Walk, HasTheRequestedFramesTimesConfidenceAndSource) {
  WalkOptions options;
  options.duration_s = 2.5;
  options.rate_hz = 30.0;
  const motion::Recording walk = MakeWalk(options);
  ASSERT_EQ(walk.frame_count(), 75);  // round(2.5 s · 30 Hz)
  EXPECT_EQ(walk.skeleton.name(), "cmu21");
  EXPECT_EQ(walk.skeleton.joint_count(), 21);
  EXPECT_DOUBLE_EQ(walk.nominal_rate_hz, 30.0);
  EXPECT_EQ(walk.source, "synthetic:2.5");
  for (int k = 0; k < walk.frame_count(); ++k) {
    EXPECT_EQ(walk.frames[k].capture_time_us, motion::UniformTimeUs(k, 30.0));
    EXPECT_EQ(walk.frames[k].positions_m.cols(), 21);
    EXPECT_TRUE(MatricesNear(walk.frames[k].confidence, Eigen::VectorXd::Ones(21), 0.0));
    EXPECT_TRUE(walk.frames[k].positions_m.allFinite());
  }
}

TEST(Walk, RootMovesForwardAtTheDrawnSpeedWithinTheOptionsRange) {
  for (uint64_t seed : {1, 2, 3, 4, 5}) {
    WalkOptions options;
    options.seed = seed;
    absl::StatusOr<WalkParameters> parameters = DrawWalkParameters(options);
    ASSERT_THAT(parameters, IsOk());
    const motion::Recording walk = MakeWalk(options);
    const int hips = Joint(walk, "Hips");
    const motion::Frame& first = walk.frames.front();
    const motion::Frame& last = walk.frames.back();
    const double speed_m_per_s = (last.positions_m(2, hips) - first.positions_m(2, hips)) /
                                 (last.capture_time_s() - first.capture_time_s());
    // (W6) z = v·t: the displacement over the time is v exactly.
    EXPECT_NEAR(speed_m_per_s, parameters->speed_m_per_s, 1e-9);
    EXPECT_GE(speed_m_per_s, options.speed_m_per_s - options.speed_spread_m_per_s);
    EXPECT_LE(speed_m_per_s, options.speed_m_per_s + options.speed_spread_m_per_s);
    // Sideways the root only sways (±0.012 H), it does not drift.
    EXPECT_LT(std::abs(last.positions_m(0, hips) - first.positions_m(0, hips)), 0.06);
  }
}

TEST(Walk, FeetAlternate) {
  WalkOptions options;
  options.cadence_spread_steps_per_min = 0.0;
  const motion::Recording walk = MakeWalk(options);
  const int left = Joint(walk, "LeftFoot");
  const int right = Joint(walk, "RightFoot");
  // Which foot is ahead flips twice per stride; strides = t · cadence / 120.
  int flips = 0;
  for (int k = 1; k < walk.frame_count(); ++k) {
    const auto ahead = [&](int i) {
      return walk.frames[i].positions_m(2, left) > walk.frames[i].positions_m(2, right);
    };
    if (ahead(k) != ahead(k - 1)) ++flips;
  }
  const double strides = walk.duration_s() * options.cadence_steps_per_min / 120.0;
  EXPECT_NEAR(flips, 2.0 * strides, 2.0);
  // When the left ankle is highest (mid-swing), the right one is on the ground.
  for (const auto& [swing, stance] : {std::pair{left, right}, std::pair{right, left}}) {
    int highest = 0;
    for (int k = 0; k < walk.frame_count(); ++k) {
      if (walk.frames[k].positions_m(1, swing) > walk.frames[highest].positions_m(1, swing)) {
        highest = k;
      }
    }
    EXPECT_GT(
        walk.frames[highest].positions_m(1, swing) - walk.frames[highest].positions_m(1, stance),
        0.1);
  }
}

TEST(Walk, KneeFlexionHasTheTwoHumpsWithinZeroToSeventyDegrees) {
  WalkOptions options;
  options.seed = 11;
  const motion::Recording walk = MakeWalk(options);
  for (const auto& leg : {std::vector<const char*>{"LeftUpLeg", "LeftLeg", "LeftFoot"},
                          std::vector<const char*>{"RightUpLeg", "RightLeg", "RightFoot"}}) {
    const int hip = Joint(walk, leg[0]);
    const int knee = Joint(walk, leg[1]);
    const int ankle = Joint(walk, leg[2]);
    std::vector<double> flexion_deg;
    for (const motion::Frame& frame : walk.frames) {
      flexion_deg.push_back(KneeFlexionDeg(frame.positions_m, hip, knee, ankle));
    }
    const double low = *std::min_element(flexion_deg.begin(), flexion_deg.end());
    const double high = *std::max_element(flexion_deg.begin(), flexion_deg.end());
    // Key points (W2): 3° at heel strike, 60° in swing.
    EXPECT_GE(low, 0.0);
    EXPECT_LT(low, 6.0);
    EXPECT_GT(high, 55.0);
    EXPECT_LE(high, 70.0);
    // Two humps per stride: local maxima above 10° (the stance hump is 17°,
    // the swing hump 60°), counted over the whole strides.
    int humps = 0;
    for (size_t k = 1; k + 1 < flexion_deg.size(); ++k) {
      if (flexion_deg[k] > 10.0 && flexion_deg[k] > flexion_deg[k - 1] &&
          flexion_deg[k] >= flexion_deg[k + 1]) {
        ++humps;
      }
    }
    absl::StatusOr<WalkParameters> parameters = DrawWalkParameters(options);
    ASSERT_THAT(parameters, IsOk());
    const double strides = walk.duration_s() * parameters->cadence_steps_per_min / 120.0;
    EXPECT_NEAR(humps, 2.0 * strides, 2.0) << leg[1];
  }
}

TEST(Walk, HipFlexionInThePelvisFrameSpansThirtyToMinusTen) {
  // Hip flexion by algorithms.md §5.2 (pelvis frame from both hips and Spine).
  // Expected: the (W1) key points, +31° at 87 % and −10° at 50 %; the pelvis
  // rotation and obliquity (W4) move the measured angle by a degree or so.
  WalkOptions options;
  const motion::Recording walk = MakeWalk(options);
  const int left_hip = Joint(walk, "LeftUpLeg");
  const int right_hip = Joint(walk, "RightUpLeg");
  const int spine = Joint(walk, "Spine");
  const int left_knee = Joint(walk, "LeftLeg");
  double low = 1e9, high = -1e9;
  for (const motion::Frame& frame : walk.frames) {
    const motion::Positions& p = frame.positions_m;
    const Eigen::Vector3d z = (p.col(right_hip) - p.col(left_hip)).normalized();
    const Eigen::Vector3d u = p.col(spine) - 0.5 * (p.col(right_hip) + p.col(left_hip));
    const Eigen::Vector3d y = (u - u.dot(z) * z).normalized();
    const Eigen::Vector3d x = y.cross(z);
    const Eigen::Vector3d d = (p.col(left_knee) - p.col(left_hip)).normalized();
    const double flexion_deg = Degrees(std::atan2(d.dot(x), -d.dot(y)));
    low = std::min(low, flexion_deg);
    high = std::max(high, flexion_deg);
  }
  EXPECT_NEAR(high, 31.0, 2.0);
  EXPECT_NEAR(low, -10.0, 2.0);
}

TEST(Walk, NoJointGoesBelowTheFloorAndAFootIsAlwaysOnIt) {
  for (uint64_t seed : {1, 2, 3}) {
    WalkOptions options;
    options.seed = seed;
    const motion::Recording walk = MakeWalk(options);
    for (const motion::Frame& frame : walk.frames) {
      const double lowest_m = frame.positions_m.row(1).minCoeff();
      // (W6) puts the lowest heel or toe at y = 0; the toe bases are joints,
      // the heels are 0.039 H below the ankles at most.
      EXPECT_GE(lowest_m, -1e-9) << "t = " << frame.capture_time_s();
      EXPECT_LE(lowest_m, 0.039 * 2.5) << "t = " << frame.capture_time_s();
    }
  }
}

TEST(Walk, CadenceMatchesTheLeftAnkleHeightPeriod) {
  // Stride period = 120 / cadence s (two steps); measured between upward
  // crossings of the mean left-ankle height.
  for (double spread : {0.0, 5.0}) {
    for (uint64_t seed : {1, 9}) {
      WalkOptions options;
      options.seed = seed;
      options.duration_s = 20.0;
      options.cadence_spread_steps_per_min = spread;
      const motion::Recording walk = MakeWalk(options);
      const std::vector<double> crossings = UpwardMeanCrossings(walk, Joint(walk, "LeftFoot"), 1);
      ASSERT_GE(crossings.size(), 10u);
      const double period_s =
          (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
      const double cadence = 120.0 / period_s;
      absl::StatusOr<WalkParameters> parameters = DrawWalkParameters(options);
      ASSERT_THAT(parameters, IsOk());
      EXPECT_NEAR(cadence, parameters->cadence_steps_per_min, 0.2);
      EXPECT_GE(cadence, options.cadence_steps_per_min - spread - 0.2);
      EXPECT_LE(cadence, options.cadence_steps_per_min + spread + 0.2);
    }
  }
}

TEST(Walk, SameSeedGivesTheSameRecordingAndOtherSeedsDiffer) {
  WalkOptions options;
  options.duration_s = 2.0;
  options.seed = 42;
  const motion::Recording a = MakeWalk(options);
  const motion::Recording b = MakeWalk(options);
  options.seed = 43;
  const motion::Recording c = MakeWalk(options);
  ASSERT_EQ(a.frame_count(), b.frame_count());
  ASSERT_EQ(a.frame_count(), c.frame_count());
  double largest_difference_m = 0.0;
  for (int k = 0; k < a.frame_count(); ++k) {
    EXPECT_TRUE(MatricesNear(a.frames[k].positions_m, b.frames[k].positions_m, 0.0));
    largest_difference_m =
        std::max(largest_difference_m,
                 (a.frames[k].positions_m - c.frames[k].positions_m).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(largest_difference_m, 0.01);
}

TEST(Walk, Lower6IsTheLegsOfTheSameBody) {
  WalkOptions options;
  options.duration_s = 1.0;
  const motion::Recording full = MakeWalk(options);
  options.skeleton = "lower6";
  const motion::Recording legs = MakeWalk(options);
  absl::StatusOr<skeleton::JointMap> map = skeleton::BuiltInMap("cmu21", "lower6");
  ASSERT_THAT(map, IsOk());
  ASSERT_EQ(full.frame_count(), legs.frame_count());
  for (int k = 0; k < legs.frame_count(); ++k) {
    for (int j = 0; j < legs.skeleton.joint_count(); ++j) {
      EXPECT_TRUE(MatricesNear(legs.frames[k].positions_m.col(j),
                               full.frames[k].positions_m.col(map->source_joint[j]), 0.0));
    }
  }
}

TEST(WalkOptions, DefaultsAreValid) { EXPECT_THAT(WalkOptions().Validate(), IsOk()); }

TEST(WalkOptions, RejectsWhatCannotBeWalked) {
  const auto invalid = [](auto change) {
    WalkOptions options;
    change(options);
    return options;
  };
  EXPECT_THAT(Walk(invalid([](WalkOptions& o) { o.skeleton = "kinect_v2"; })),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("kinect_v2")));
  EXPECT_THAT(invalid([](WalkOptions& o) { o.duration_s = 0.0; }).Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("duration_s")));
  EXPECT_THAT(invalid([](WalkOptions& o) { o.rate_hz = std::nan(""); }).Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("rate_hz")));
  EXPECT_THAT(invalid([](WalkOptions& o) { o.duration_s = 1e-4; }).Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frames")));
  EXPECT_THAT(invalid([](WalkOptions& o) { o.speed_spread_m_per_s = 2.0; }).Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("speed_m_per_s")));
  EXPECT_THAT(invalid([](WalkOptions& o) { o.cadence_spread_steps_per_min = -1.0; }).Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("cadence")));
  EXPECT_THAT(invalid([](WalkOptions& o) { o.body_height_m = 3.0; }).Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("body_height_m")));
  EXPECT_THAT(DrawWalkParameters(invalid([](WalkOptions& o) { o.speed_m_per_s = 0.0; })),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("speed")));
}

}  // namespace
}  // namespace mocap::synth
