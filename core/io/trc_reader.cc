#include "core/io/trc_reader.h"

#include <cmath>
#include <limits>
#include <optional>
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

// The joint of `skeleton` a marker stands for: through the map when there is
// one, else the same name, else the same name ignoring case.
int JointOfMarker(const skeleton::Skeleton& skeleton, const ColumnMap& map,
                  const std::string& marker) {
  if (!map.empty()) return skeleton.FindJoint(map.JointFor(marker));
  const int exact = skeleton.FindJoint(marker);
  if (exact != skeleton::kNoJoint) return exact;
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    if (absl::EqualsIgnoreCase(skeleton.joint_names()[j], marker)) return j;
  }
  return skeleton::kNoJoint;
}

int CountMatches(const skeleton::Skeleton& skeleton, const ColumnMap& map,
                 const std::vector<std::string>& markers) {
  int count = 0;
  for (const std::string& marker : markers) {
    if (JointOfMarker(skeleton, map, marker) != skeleton::kNoJoint) ++count;
  }
  return count;
}

bool IsMissingCell(absl::string_view field) {
  return field.empty() || absl::EqualsIgnoreCase(field, "nan");
}

}  // namespace

absl::Status TrcReadOptions::Validate() const {
  if (!skeleton.empty()) {
    absl::StatusOr<skeleton::Skeleton> built_in = skeleton::BuiltIn(skeleton);
    if (!built_in.ok()) return absl::InvalidArgumentError(built_in.status().message());
  }
  if (!units.empty()) {
    if (absl::StatusOr<double> scale = UnitsToMetres(units); !scale.ok()) return scale.status();
  }
  return absl::OkStatus();
}

absl::StatusOr<motion::Recording> ReadTrc(const std::string& path, const TrcReadOptions& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  absl::StatusOr<TextFile> read = TextFile::Read(path);
  if (!read.ok()) return read.status();
  TextFile& file = *read;
  if (file.IsBlank()) return file.FileError("empty file");

  // Line 1: PathFileType; lines 2-3: header keys and values.
  absl::string_view line;
  file.NextLine(&line);
  absl::ConsumePrefix(&line, "\xEF\xBB\xBF");
  if (!absl::StartsWith(absl::StripAsciiWhitespace(line), "PathFileType")) {
    return file.Error("not a TRC file: the first line must start with 'PathFileType'");
  }
  if (!file.NextLine(&line)) return file.Error("no header keys line (DataRate ... Units ...)");
  std::vector<std::string> keys;
  for (absl::string_view key : SplitFields(line, '\t'))
    keys.emplace_back(absl::StripAsciiWhitespace(key));
  const int keys_line = file.line_number();
  if (!file.NextLine(&line)) return file.ErrorAt(keys_line, "no header values line after the keys");
  std::vector<absl::string_view> values = SplitFields(line, '\t');
  auto value_of = [&](absl::string_view key) -> std::optional<std::string> {
    for (size_t i = 0; i < keys.size() && i < values.size(); ++i) {
      if (keys[i] == key) return std::string(absl::StripAsciiWhitespace(values[i]));
    }
    return std::nullopt;
  };
  const std::optional<std::string> units = value_of("Units");
  if (!units && options.units.empty()) return file.ErrorAt(keys_line, "the header has no 'Units'");
  absl::StatusOr<double> scale = UnitsToMetres(options.units.empty() ? *units : options.units);
  if (!scale.ok()) return file.Error(scale.status().message());
  const std::optional<std::string> marker_text = value_of("NumMarkers");
  int marker_count = 0;
  if (!marker_text || !ParseInt(*marker_text, &marker_count) || marker_count <= 0) {
    return file.ErrorAt(keys_line, "the header has no NumMarkers > 0");
  }
  double rate_hz = 0.0;
  if (std::optional<std::string> rate = value_of("DataRate")) ParseFiniteDouble(*rate, &rate_hz);

  // Line 4: Frame#, Time, then each marker name (followed by two empty cells).
  if (!file.NextLine(&line) || !absl::StartsWith(absl::StripAsciiWhitespace(line), "Frame#")) {
    return file.Error("expected the marker names line 'Frame#<TAB>Time<TAB>...'");
  }
  const int names_line = file.line_number();
  std::vector<std::string> markers;
  {
    std::vector<absl::string_view> names = SplitFields(line, '\t');
    for (size_t i = 2; i < names.size(); ++i) {
      const absl::string_view name = absl::StripAsciiWhitespace(names[i]);
      if (!name.empty()) markers.emplace_back(name);
    }
  }
  if (static_cast<int>(markers.size()) != marker_count) {
    return file.Error(
        absl::StrCat(markers.size(), " marker names, but NumMarkers is ", marker_count));
  }
  // Line 5: X1 Y1 Z1 ...
  if (!file.NextLine(&line)) return file.Error("no X1 Y1 Z1 line after the marker names");

  // The skeleton: given, or the built-in matching most markers.
  std::optional<skeleton::Skeleton> skeleton;
  if (!options.skeleton.empty()) {
    skeleton = *skeleton::BuiltIn(options.skeleton);
  } else {
    int best = 0;
    for (const std::string& name : skeleton::BuiltInNames()) {
      absl::StatusOr<skeleton::Skeleton> candidate = skeleton::BuiltIn(name);
      if (!candidate.ok()) return candidate.status();
      const int matches = CountMatches(*candidate, options.joint_map, markers);
      if (matches > best ||
          (matches == best && matches > 0 && candidate->joint_count() < skeleton->joint_count())) {
        best = matches;
        skeleton = *std::move(candidate);
      }
    }
  }
  if (!skeleton || CountMatches(*skeleton, options.joint_map, markers) == 0) {
    return file.ErrorAt(
        names_line,
        absl::StrCat("no marker names a joint of ",
                     skeleton ? skeleton->name() : "any built-in skeleton", " (first marker '",
                     markers.front(), "'; --skeleton and --joint_map say which marker is which)"));
  }
  if (absl::Status checked = options.joint_map.CheckJoints(*skeleton); !checked.ok())
    return checked;
  const int joint_count = skeleton->joint_count();
  std::vector<int> joint_of(markers.size());
  std::vector<bool> has_marker(joint_count, false);
  std::vector<std::string> ignored;
  for (size_t m = 0; m < markers.size(); ++m) {
    joint_of[m] = JointOfMarker(*skeleton, options.joint_map, markers[m]);
    if (joint_of[m] == skeleton::kNoJoint) {
      ignored.push_back(markers[m]);
    } else if (has_marker[joint_of[m]]) {
      return file.ErrorAt(names_line, absl::StrCat("two markers for joint '",
                                                   skeleton->joint_names()[joint_of[m]], "'"));
    } else {
      has_marker[joint_of[m]] = true;
    }
  }

  motion::Recording recording;
  recording.source = path;
  if (!ignored.empty()) {
    recording.warnings.push_back(absl::StrCat(path, ":", names_line, ": ignored ", ignored.size(),
                                              " marker(s) that name no joint of ", skeleton->name(),
                                              ", e.g. '", ignored.front(), "'"));
  }
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const size_t field_count = 2 + 3 * markers.size();
  while (file.NextLine(&line)) {
    if (absl::StripAsciiWhitespace(line).empty()) continue;
    std::vector<absl::string_view> fields = SplitFields(line, '\t');
    // Writers drop the empty cells of missing markers at a row's end.
    const bool short_row = fields.size() < field_count;
    if (short_row && !recording.frames.empty() && file.RestIsBlank()) {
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
    const absl::string_view time_field = absl::StripAsciiWhitespace(fields[1]);
    if (!ParseFiniteDouble(time_field, &time_s)) {
      return file.Error(absl::StrCat("'", time_field, "' is not a number (Time)"));
    }
    motion::Frame frame = motion::Frame::Zero(joint_count, std::llround(time_s * 1e6));
    if (!recording.frames.empty() &&
        frame.capture_time_us <= recording.frames.back().capture_time_us) {
      return file.Error(absl::StrCat("Time ", time_field, " s does not increase"));
    }
    for (int j = 0; j < joint_count; ++j) {
      if (!has_marker[j]) {
        frame.positions_m.col(j).setConstant(kNaN);
        frame.confidence[j] = 0.0;
      }
    }
    for (size_t m = 0; m < markers.size(); ++m) {
      const int j = joint_of[m];
      if (j == skeleton::kNoJoint) continue;
      for (int axis = 0; axis < 3; ++axis) {
        const absl::string_view field = absl::StripAsciiWhitespace(fields[2 + 3 * m + axis]);
        double value = 0.0;
        if (IsMissingCell(field)) {
          frame.positions_m.col(j).setConstant(kNaN);
          frame.confidence[j] = 0.0;
          break;
        }
        if (!ParseFiniteDouble(field, &value)) {
          return file.Error(absl::StrCat("'", field, "' is not a number (", markers[m], " ",
                                         std::string(1, "XYZ"[axis]), ")"));
        }
        frame.positions_m(axis, j) = value * *scale;
      }
    }
    recording.frames.push_back(std::move(frame));
  }
  if (recording.frames.empty()) return file.FileError("no rows after the header");
  recording.nominal_rate_hz =
      rate_hz > 0.0 && std::isfinite(rate_hz) ? rate_hz : MedianRateHz(recording.frames);
  recording.skeleton = *std::move(skeleton);
  return recording;
}

}  // namespace mocap::io
