#include "core/noise/awgn.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace mocap::noise {

absl::Status AwgnOptions::Validate() const {
  if (!std::isfinite(sigma_m) || sigma_m < 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("AwgnOptions: sigma_m ", sigma_m, " must be finite and >= 0"));
  }
  return absl::OkStatus();
}

absl::Status CheckShape(const motion::Recording& recording) {
  const int joint_count = recording.skeleton.joint_count();
  for (int k = 0; k < recording.frame_count(); ++k) {
    const motion::Frame& frame = recording.frames[k];
    if (frame.positions_m.cols() != joint_count || frame.confidence.size() != joint_count) {
      return absl::InvalidArgumentError(
          absl::StrCat("frame ", k, " has ", frame.positions_m.cols(), " positions and ",
                       frame.confidence.size(), " confidences; skeleton ",
                       recording.skeleton.name(), " has ", joint_count, " joints"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<motion::Recording> AddAwgn(const motion::Recording& clean,
                                          const AwgnOptions& options, std::mt19937_64& engine) {
  absl::Status status = options.Validate();
  if (!status.ok()) return status;
  status = CheckShape(clean);
  if (!status.ok()) return status;
  std::normal_distribution<double> standard_normal(0.0, 1.0);
  motion::Recording noisy = clean;
  for (motion::Frame& frame : noisy.frames) {
    for (int j = 0; j < frame.positions_m.cols(); ++j) {
      for (int d = 0; d < 3; ++d) {
        frame.positions_m(d, j) += options.sigma_m * standard_normal(engine);  // (N1)
      }
    }
  }
  return noisy;
}

}  // namespace mocap::noise
