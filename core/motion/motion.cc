#include "core/motion/motion.h"

#include <cassert>
#include <cmath>

namespace mocap::motion {

Frame Frame::Zero(int joint_count, int64_t capture_time_us) {
  Frame frame;
  frame.capture_time_us = capture_time_us;
  frame.positions_m = Positions::Zero(3, joint_count);
  frame.confidence = Eigen::VectorXd::Ones(joint_count);
  return frame;
}

double Recording::duration_s() const {
  if (frames.size() < 2) return 0.0;
  return static_cast<double>(frames.back().capture_time_us - frames.front().capture_time_us) * 1e-6;
}

int64_t UniformTimeUs(int64_t frame_index, double rate_hz) {
  return std::llround(static_cast<double>(frame_index) * 1e6 / rate_hz);
}

Recording Decimate(const Recording& recording, int factor) {
  assert(factor >= 1);
  Recording out;
  out.skeleton = recording.skeleton;
  out.nominal_rate_hz = recording.nominal_rate_hz / factor;
  out.source = recording.source;
  out.frames.reserve(recording.frames.size() / factor + 1);
  for (size_t k = 0; k < recording.frames.size(); k += factor)
    out.frames.push_back(recording.frames[k]);
  return out;
}

Eigen::VectorXd BoneLengths(const skeleton::Skeleton& skeleton, const Positions& positions_m) {
  Eigen::VectorXd lengths(skeleton.bone_count());
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    const skeleton::Bone& bone = skeleton.bones()[m];
    lengths[m] = (positions_m.col(bone.child) - positions_m.col(bone.parent)).norm();
  }
  return lengths;
}

}  // namespace mocap::motion
