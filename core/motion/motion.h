// Frame and Recording: what a capture station sends, one skeleton pose at a
// time, and a whole take of them.
//
// A Frame holds J joint positions in metres (column j = joint j of the
// skeleton, rows x, y, z in the recording's own axes), each joint's confidence
// in [0, 1] (0 = the sensor lost the joint) and the capture time in
// microseconds on the station's clock. Filters take Δt from these times, not
// from the nominal rate, because real sensors jitter and drop frames.
//
//   Recording take{*skeleton::BuiltIn("lower6"), {}, 30.0, "synthetic"};
//   take.frames.push_back(Frame::Zero(take.skeleton.joint_count(), /*time_us=*/0));
//   Recording slow = Decimate(take, 4);  // every 4th frame, nominal rate / 4
#ifndef MOCAP_CORE_MOTION_MOTION_H_
#define MOCAP_CORE_MOTION_MOTION_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "core/skeleton/skeleton.h"

namespace mocap::motion {

using Position = Eigen::Vector3d;    // metres
using Positions = Eigen::Matrix3Xd;  // 3×J, metres

struct Frame {
  int64_t capture_time_us = 0;  // station clock, microseconds
  Positions positions_m;        // 3×J
  Eigen::VectorXd confidence;   // J, in [0, 1]; 0 = joint missing

  // A frame of J joints at the origin with full confidence.
  static Frame Zero(int joint_count, int64_t capture_time_us);

  int joint_count() const { return static_cast<int>(positions_m.cols()); }
  double capture_time_s() const { return static_cast<double>(capture_time_us) * 1e-6; }
};

struct Recording {
  skeleton::Skeleton skeleton;
  std::vector<Frame> frames;
  double nominal_rate_hz = 0.0;  // what the source says; Δt comes from the frames' times
  std::string source;            // where it came from (file paths, "synthetic:..." etc.)
  // What a reader accepted but the user should know ("PATH:LINE: ..."), e.g.
  // a cut-off last frame that was dropped.
  std::vector<std::string> warnings = {};

  int frame_count() const { return static_cast<int>(frames.size()); }
  // Duration from the first to the last capture time, in seconds.
  double duration_s() const;
};

// Frame k (0 ≤ k < count, asked in order) of a sequence that need not be
// held as a Recording: what the streaming writers (WriteCsv, WriteTrc) take.
// The reference stays valid until the next call.
using FrameSource = std::function<const Frame&(int k)>;

// Capture time of frame k at a uniform rate, rounded to the microsecond.
int64_t UniformTimeUs(int64_t frame_index, double rate_hz);

// Keeps frames 0, factor, 2·factor, ... with their own capture times; the
// nominal rate is divided by factor. factor must be ≥ 1.
Recording Decimate(const Recording& recording, int factor);

// Per-bone lengths of one pose, in skeleton bone order, metres.
Eigen::VectorXd BoneLengths(const skeleton::Skeleton& skeleton, const Positions& positions_m);

}  // namespace mocap::motion

#endif  // MOCAP_CORE_MOTION_MOTION_H_
