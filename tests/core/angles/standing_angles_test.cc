// The built-in sensor skeletons' angles read about 0 in upright standing, on
// real recordings of ../shared/data (skipped, saying which file, where absent):
// the standing trials of UI-PRMD subject 1, episode 5 (the reported episode;
// the hip flexion offset of kinect_v2 was measured on episode 2's Vicon
// reference, core/skeleton/builtin.cc), and the Krajjat Kinect v2 file, whose
// subject stands still for its first second.
#include <cmath>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "core/angles/joint_angles.h"
#include "core/io/recording_spec.h"
#include "gtest/gtest.h"
#include "tests/testing/shared_data.h"

namespace mocap::angles {
namespace {

// Each angle's mean over the frames in the first window_s seconds (NaN values left out).
Eigen::VectorXd MeanAngles(const motion::Recording& recording, double window_s) {
  const JointAngles angles = *JointAngles::Create(recording.skeleton, {});
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(angles.angle_count());
  Eigen::VectorXd count = Eigen::VectorXd::Zero(angles.angle_count());
  Eigen::VectorXd frame_deg(angles.angle_count());
  const int64_t start_us = recording.frames.front().capture_time_us;
  for (const motion::Frame& frame : recording.frames) {
    if (frame.capture_time_us - start_us > static_cast<int64_t>(window_s * 1e6)) break;
    angles.Compute(frame.positions_m, frame_deg);
    for (int a = 0; a < angles.angle_count(); ++a) {
      if (std::isfinite(frame_deg[a])) {
        sum[a] += frame_deg[a];
        count[a] += 1.0;
      }
    }
  }
  return sum.array() / count.array();
}

double Named(const motion::Recording& recording, const Eigen::VectorXd& values,
             const std::string& name) {
  const std::vector<skeleton::AngleDefinition>& definitions = recording.skeleton.angles();
  for (size_t a = 0; a < definitions.size(); ++a) {
    if (definitions[a].name == name) return values[static_cast<Eigen::Index>(a)];
  }
  ADD_FAILURE() << "no angle " << name;
  return std::nan("");
}

TEST(StandingAngles, UiPrmdStandingTrialsReadNearZeroHipAndKneeFlexion) {
  // m07–m10: standing shoulder exercises, the subject upright at the start.
  for (const char* trial : {"m07", "m08", "m09", "m10"}) {
    for (const char* system : {"kinect", "vicon"}) {
      const std::string file =
          std::string("paired/ui-prmd/") + trial + "_s01_e05_" + system + ".csv";
      MOCAP_REQUIRE_SHARED_DATA(path, file);
      absl::StatusOr<motion::Recording> recording = io::LoadRecording(path, {});
      ASSERT_TRUE(recording.ok()) << recording.status();
      ASSERT_EQ(recording->skeleton.name(), "kinect_v2");
      const Eigen::VectorXd mean = MeanAngles(*recording, 0.2);
      for (const char* name : {"left_hip_flexion", "right_hip_flexion"}) {
        // Without the offset these read −11° to −19° (Kinect) and −13° to −17° (Vicon).
        EXPECT_NEAR(Named(*recording, mean, name), 0.0, 5.0) << file << " " << name;
      }
      for (const char* name : {"left_knee_flexion", "right_knee_flexion"}) {
        // The Vicon knee centres are placed with an assumed 55 mm offset
        // (the data's README) and read about −5° (slight hyperextension).
        EXPECT_NEAR(Named(*recording, mean, name), 0.0, 7.0) << file << " " << name;
      }
    }
  }
}

TEST(StandingAngles, TheKrajjatKinectFileReadsNearZeroHipFlexionStanding) {
  MOCAP_REQUIRE_SHARED_DATA(path, "kinect/kinect_v2_krajjat_sequence.tsv");
  absl::StatusOr<motion::Recording> recording = io::LoadRecording(path, {});
  ASSERT_TRUE(recording.ok()) << recording.status();
  const Eigen::VectorXd mean = MeanAngles(*recording, 1.0);
  // −11.5° and −13.2° without the offset.
  EXPECT_NEAR(Named(*recording, mean, "left_hip_flexion"), 0.0, 5.0);
  EXPECT_NEAR(Named(*recording, mean, "right_hip_flexion"), 0.0, 5.0);
  // The knees are the sensor's, not the definition's: this file's right ankle
  // sits 10 cm anterior of its knee (a 44.7 cm shank against the left's
  // 37.1 cm), so its right knee reads about −15° standing (docs/angles.md).
}

}  // namespace
}  // namespace mocap::angles
