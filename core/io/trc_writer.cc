#include "core/io/trc_writer.h"

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/io/fixed_format.h"
#include "core/io/text_file.h"

namespace mocap::io {
namespace {
constexpr int kDecimals = 6;
}  // namespace

namespace {

std::string TrcHeader(const std::vector<std::string>& markers, double rate_hz, int frame_count,
                      absl::string_view file_name) {
  const int marker_count = static_cast<int>(markers.size());
  const std::string rate = FormatFixed(rate_hz, kDecimals);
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
  return text;
}

void AppendTrcRow(int k, const motion::Frame& frame, int marker_count, std::string& text) {
  absl::StrAppend(&text, k + 1, "\t", FormatSecondsFromUs(frame.capture_time_us));
  for (int m = 0; m < marker_count && m < frame.positions_m.cols(); ++m) {
    for (int axis = 0; axis < 3; ++axis) {
      absl::StrAppend(&text, "\t", FormatFixed(frame.positions_m(axis, m), kDecimals));
    }
  }
  text += '\n';
}

constexpr size_t kWriteChunkBytes = 1 << 20;  // rows go to the file in pieces of this size

absl::string_view FileNameOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? absl::string_view(path)
                                    : absl::string_view(path).substr(slash + 1);
}

}  // namespace

std::string FormatTrc(const motion::Recording& recording, absl::string_view file_name) {
  const std::vector<std::string>& markers = recording.skeleton.joint_names();
  std::string text =
      TrcHeader(markers, recording.nominal_rate_hz, recording.frame_count(), file_name);
  for (int k = 0; k < recording.frame_count(); ++k) {
    AppendTrcRow(k, recording.frames[k], static_cast<int>(markers.size()), text);
  }
  return text;
}

absl::Status WriteTrc(const std::string& path, const skeleton::Skeleton& skeleton,
                      double nominal_rate_hz, int frame_count,
                      const motion::FrameSource& frame_at) {
  absl::StatusOr<TextFileWriter> writer = TextFileWriter::Open(path);
  if (!writer.ok()) return writer.status();
  const std::vector<std::string>& markers = skeleton.joint_names();
  std::string chunk = TrcHeader(markers, nominal_rate_hz, frame_count, FileNameOf(path));
  for (int k = 0; k < frame_count; ++k) {
    AppendTrcRow(k, frame_at(k), static_cast<int>(markers.size()), chunk);
    if (chunk.size() >= kWriteChunkBytes) {
      if (absl::Status appended = writer->Append(chunk); !appended.ok()) return appended;
      chunk.clear();
    }
  }
  if (absl::Status appended = writer->Append(chunk); !appended.ok()) return appended;
  return writer->Commit();
}

absl::Status WriteTrc(const std::string& path, const motion::Recording& recording) {
  return WriteTrc(path, recording.skeleton, recording.nominal_rate_hz, recording.frame_count(),
                  [&recording](int k) -> const motion::Frame& { return recording.frames[k]; });
}

}  // namespace mocap::io
