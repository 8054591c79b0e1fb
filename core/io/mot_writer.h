// Writer for OpenSim motion files (.mot, the Storage format) holding joint
// angles over time, for plotting in OpenSim or comparing with its inverse
// kinematics:
//
//   angles
//   version=1
//   nRows=343
//   nColumns=7
//   inDegrees=yes
//   endheader
//   time  left_hip_flexion  right_hip_flexion ...
//   0.000000  12.345678  -3.210000 ...
//
// Tab-separated; nColumns counts the time column; values "%.6f" in degrees,
// nan where an angle is undefined.
//
//   absl::Status written = WriteMot("angles.mot", {"left_knee_flexion"}, times_s, degrees);
#ifndef MOCAP_CORE_IO_MOT_WRITER_H_
#define MOCAP_CORE_IO_MOT_WRITER_H_

#include <string>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace mocap::io {

// The .mot text; name is its first line. values_deg is time_s.size() ×
// column_names.size(); INVALID_ARGUMENT when the sizes disagree or a column
// name is empty or holds whitespace (OpenSim splits the labels at it).
absl::StatusOr<std::string> FormatMot(absl::string_view name,
                                      const std::vector<std::string>& column_names,
                                      const std::vector<double>& time_s,
                                      const Eigen::MatrixXd& values_deg);

// Writes FormatMot(file stem of path, ...); its errors or the operating system's.
absl::Status WriteMot(const std::string& path, const std::vector<std::string>& column_names,
                      const std::vector<double>& time_s, const Eigen::MatrixXd& values_deg);

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_MOT_WRITER_H_
