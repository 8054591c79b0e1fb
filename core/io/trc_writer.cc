#include "core/io/trc_writer.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "core/io/fixed_format.h"
#include "core/io/text_file.h"

namespace mocap::io {
namespace {
constexpr int kDecimals = 6;
}  // namespace

std::string FormatTrc(const motion::Recording& recording, absl::string_view file_name) {
  const std::vector<std::string>& markers = recording.skeleton.joint_names();
  const int marker_count = static_cast<int>(markers.size());
  const std::string rate = FormatFixed(recording.nominal_rate_hz, kDecimals);
  const int frame_count = recording.frame_count();
  std::string text = absl::StrCat("PathFileType\t4\t(X/Y/Z)\t", file_name, "\n");
  text +=
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
      "OrigDataStartFrame\tOrigNumFrames\n";
  absl::StrAppend(&text, rate, "\t", rate, "\t", frame_count, "\t", marker_count, "\tm\t", rate,
                  "\t1\t", frame_count, "\n");
  // Each marker name heads its three columns.
  text += "Frame#\tTime";
  for (const std::string& marker : markers) absl::StrAppend(&text, "\t", marker, "\t\t");
  text += "\n\t";
  for (int m = 1; m <= marker_count; ++m) absl::StrAppend(&text, "\tX", m, "\tY", m, "\tZ", m);
  text += "\n\n";
  for (int k = 0; k < frame_count; ++k) {
    const motion::Frame& frame = recording.frames[k];
    absl::StrAppend(&text, k + 1, "\t", FormatSecondsFromUs(frame.capture_time_us));
    for (int m = 0; m < marker_count && m < frame.positions_m.cols(); ++m) {
      for (int axis = 0; axis < 3; ++axis) {
        absl::StrAppend(&text, "\t", FormatFixed(frame.positions_m(axis, m), kDecimals));
      }
    }
    text += '\n';
  }
  return text;
}

absl::Status WriteTrc(const std::string& path, const motion::Recording& recording) {
  const size_t slash = path.find_last_of('/');
  const absl::string_view file_name = slash == std::string::npos
                                          ? absl::string_view(path)
                                          : absl::string_view(path).substr(slash + 1);
  return WriteTextFile(path, FormatTrc(recording, file_name));
}

}  // namespace mocap::io
