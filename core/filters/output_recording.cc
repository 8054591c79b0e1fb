#include "core/filters/output_recording.h"

#include <limits>

#include "absl/strings/str_cat.h"

namespace mocap::filters {

absl::StatusOr<motion::Recording> OutputRecording(const motion::Recording& input,
                                                  absl::string_view stage) {
  const int joint_count = input.skeleton.joint_count();
  motion::Recording out;
  out.skeleton = input.skeleton;
  out.nominal_rate_hz = input.nominal_rate_hz;
  out.source = absl::StrCat(input.source, " | ", stage);
  out.frames.reserve(input.frames.size());
  for (const motion::Frame& frame : input.frames) {
    if (frame.positions_m.cols() != joint_count ||
        (frame.confidence.size() != 0 && frame.confidence.size() != joint_count)) {
      return absl::InvalidArgumentError(absl::StrCat("frame at ", frame.capture_time_us,
                                                     " us does not have ", joint_count, " joints"));
    }
    motion::Frame result;
    result.capture_time_us = frame.capture_time_us;
    result.positions_m =
        motion::Positions::Constant(3, joint_count, std::numeric_limits<double>::quiet_NaN());
    result.confidence = Eigen::VectorXd::Zero(joint_count);
    out.frames.push_back(std::move(result));
  }
  return out;
}

}  // namespace mocap::filters
