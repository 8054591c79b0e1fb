#include "core/io/kinect_tsv_reader.h"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "core/io/median_rate.h"
#include "core/io/text_file.h"
#include "core/skeleton/builtin.h"

namespace mocap::io {
namespace {

constexpr const char* kAxisSuffixes[] = {"_X", "_Y", "_Z"};

}  // namespace

absl::StatusOr<motion::Recording> ReadKinectTsv(const std::string& path) {
  absl::StatusOr<TextFile> read = TextFile::Read(path);
  if (!read.ok()) return read.status();
  TextFile& file = *read;
  if (file.IsBlank()) return file.FileError("empty file");
  absl::StatusOr<skeleton::Skeleton> kinect = skeleton::BuiltIn("kinect_v2");
  if (!kinect.ok()) return kinect.status();
  const int joint_count = kinect->joint_count();

  // Metadata lines up to the "Timestamp" header.
  absl::string_view line;
  std::vector<absl::string_view> names;
  while (file.NextLine(&line)) {
    std::vector<absl::string_view> fields = SplitFields(line, '\t');
    if (absl::StripAsciiWhitespace(fields[0]) == "Timestamp") {
      names = std::move(fields);
      break;
    }
  }
  if (names.empty()) return file.FileError("no header line starting with 'Timestamp'");
  const int header_line = file.line_number();

  // Column c (after Timestamp) -> (joint, axis).
  std::vector<std::pair<int, int>> targets;
  std::vector<int> found(joint_count * 3, 0);
  for (size_t c = 1; c < names.size(); ++c) {
    const absl::string_view name = absl::StripAsciiWhitespace(names[c]);
    int axis = -1;
    absl::string_view joint = name;
    for (int a = 0; a < 3 && axis < 0; ++a) {
      if (absl::ConsumeSuffix(&joint, kAxisSuffixes[a])) axis = a;
    }
    if (axis < 0 || joint.empty()) {
      return file.Error(absl::StrCat("column '", name, "' is not <Joint>_X, _Y or _Z"));
    }
    const int j = kinect->FindJoint(joint);
    if (j == skeleton::kNoJoint) {
      return file.Error(absl::StrCat("unknown joint '", joint, "' (not a Kinect v2 joint)"));
    }
    if (found[j * 3 + axis]) return file.Error(absl::StrCat("column '", name, "' twice"));
    found[j * 3 + axis] = 1;
    targets.push_back({j, axis});
  }
  std::vector<bool> present(joint_count, false);
  for (int j = 0; j < joint_count; ++j) {
    const int axes = found[j * 3] + found[j * 3 + 1] + found[j * 3 + 2];
    if (axes != 0 && axes != 3) {
      return file.Error(absl::StrCat("joint '", kinect->joint_names()[j],
                                     "' lacks one of its _X, _Y, _Z columns"));
    }
    present[j] = axes == 3;
  }
  // An absent joint stands at its nearest present ancestor (root first, so
  // the ancestor is already placed when we reach the joint).
  std::vector<int> stand_in(joint_count, skeleton::kNoJoint);
  for (int j : kinect->topological_order()) {
    if (present[j]) {
      stand_in[j] = j;
    } else if (kinect->parents()[j] != skeleton::kNoParent) {
      stand_in[j] = stand_in[kinect->parents()[j]];
    }
  }

  motion::Recording recording;
  recording.source = path;
  const size_t field_count = names.size();
  while (file.NextLine(&line)) {
    if (absl::StripAsciiWhitespace(line).empty()) continue;
    std::vector<absl::string_view> fields = SplitFields(line, '\t');
    if (fields.size() < field_count && !recording.frames.empty() && file.RestIsBlank()) {
      recording.warnings.push_back(
          absl::StrCat(path, ":", file.line_number(), ": the last frame is cut off (",
                       fields.size(), " of ", field_count, " fields); kept the ",
                       recording.frames.size(), " complete frames before it"));
      break;
    }
    if (fields.size() != field_count) {
      return file.Error(absl::StrCat("expected ", field_count, " fields, got ", fields.size()));
    }
    double time_s = 0.0;
    const absl::string_view time_field = absl::StripAsciiWhitespace(fields[0]);
    if (!ParseFiniteDouble(time_field, &time_s)) {
      return file.Error(absl::StrCat("'", time_field, "' is not a number (Timestamp)"));
    }
    motion::Frame frame = motion::Frame::Zero(joint_count, std::llround(time_s * 1e6));
    if (!recording.frames.empty() &&
        frame.capture_time_us <= recording.frames.back().capture_time_us) {
      return file.Error(absl::StrCat("Timestamp ", time_field, " s does not increase"));
    }
    for (size_t c = 1; c < field_count; ++c) {
      const absl::string_view field = absl::StripAsciiWhitespace(fields[c]);
      double value = 0.0;
      if (!ParseFiniteDouble(field, &value)) {
        return file.Error(absl::StrCat("'", field, "' is not a number (",
                                       absl::StripAsciiWhitespace(names[c]), ")"));
      }
      frame.positions_m(targets[c - 1].second, targets[c - 1].first) = value;
    }
    for (int j = 0; j < joint_count; ++j) {
      if (present[j]) continue;
      frame.confidence[j] = 0.0;
      if (stand_in[j] != skeleton::kNoJoint)
        frame.positions_m.col(j) = frame.positions_m.col(stand_in[j]);
    }
    recording.frames.push_back(std::move(frame));
  }
  if (recording.frames.empty()) {
    return file.ErrorAt(header_line, "no rows after the Timestamp header");
  }
  recording.nominal_rate_hz = MedianRateHz(recording.frames);
  recording.skeleton = *std::move(kinect);
  return recording;
}

}  // namespace mocap::io
