#include "core/io/column_map.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/strip.h"
#include "core/io/text_file.h"

namespace mocap::io {

absl::StatusOr<double> UnitsToMetres(absl::string_view units) {
  const std::string lower = absl::AsciiStrToLower(absl::StripAsciiWhitespace(units));
  if (lower == "m" || lower == "meters" || lower == "metres" || lower == "meter") return 1.0;
  if (lower == "cm" || lower == "centimeters" || lower == "centimetres") return 0.01;
  if (lower == "mm" || lower == "millimeters" || lower == "millimetres") return 0.001;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown units '", units, "' (accepted: m, cm, mm)"));
}

absl::StatusOr<ColumnMap> ColumnMap::Read(const std::string& path) {
  absl::StatusOr<TextFile> file = TextFile::Read(path);
  if (!file.ok()) return file.status();
  std::string text;
  absl::string_view line;
  while (file->NextLine(&line)) absl::StrAppend(&text, line, "\n");
  return Parse(path, std::move(text));
}

absl::StatusOr<ColumnMap> ColumnMap::Parse(const std::string& path, std::string text) {
  TextFile file = TextFile::FromString(path, std::move(text));
  ColumnMap map;
  map.path_ = path;
  absl::string_view line;
  while (file.NextLine(&line)) {
    line = absl::StripAsciiWhitespace(line);
    absl::ConsumePrefix(&line, "\xEF\xBB\xBF");
    if (line.empty() || line[0] == '#') continue;
    std::vector<absl::string_view> fields = SplitFields(line, ',');
    if (fields.size() != 2) {
      return file.Error(
          absl::StrCat("expected 'column_name,joint', got ", fields.size(), " field(s)"));
    }
    Entry entry{std::string(absl::StripAsciiWhitespace(fields[0])),
                std::string(absl::StripAsciiWhitespace(fields[1])), file.line_number()};
    if (entry.column == "column_name" && entry.joint == "joint" && map.entries_.empty()) continue;
    if (entry.column.empty() || entry.joint.empty()) {
      return file.Error("expected 'column_name,joint' with both names");
    }
    for (const Entry& earlier : map.entries_) {
      if (earlier.column == entry.column) {
        return file.Error(absl::StrCat("column '", entry.column, "' mapped twice (first on line ",
                                       earlier.line, ")"));
      }
    }
    map.entries_.push_back(std::move(entry));
  }
  if (map.entries_.empty()) return file.FileError("no 'column_name,joint' lines");
  return map;
}

std::string ColumnMap::JointFor(absl::string_view column) const {
  for (const Entry& entry : entries_) {
    if (entry.column == column) return entry.joint;
  }
  return "";
}

absl::Status ColumnMap::CheckJoints(const skeleton::Skeleton& skeleton) const {
  for (const Entry& entry : entries_) {
    if (skeleton.FindJoint(entry.joint) == skeleton::kNoJoint) {
      return absl::InvalidArgumentError(absl::StrCat(path_, ":", entry.line, ": joint '",
                                                     entry.joint, "' is not a joint of ",
                                                     skeleton.name()));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckPlausibleUnits(const motion::Recording& recording) {
  const skeleton::Skeleton& skeleton = recording.skeleton;
  double longest = 0.0;
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    const skeleton::Bone& bone = skeleton.bones()[m];
    std::vector<double> lengths;
    for (const motion::Frame& frame : recording.frames) {
      const bool seen = frame.confidence.size() == 0 ||
                        (frame.confidence[bone.parent] > 0 && frame.confidence[bone.child] > 0);
      const double length =
          (frame.positions_m.col(bone.child) - frame.positions_m.col(bone.parent)).norm();
      if (seen && std::isfinite(length)) lengths.push_back(length);
    }
    if (lengths.empty()) continue;
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    const double median = lengths[lengths.size() / 2];
    if (median > kMaxPlausibleBoneM) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s: bone '%s' is %.4g m long (median over the frames); the units look wrong "
          "(--units m|cm|mm)",
          recording.source, bone.name, median));
    }
    longest = std::max(longest, median);
  }
  if (longest > 0.0 && longest < 1e-3) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: the longest bone is %.4g m (median over the frames); the units look wrong "
        "(--units m|cm|mm)",
        recording.source, longest));
  }
  return absl::OkStatus();
}

}  // namespace mocap::io
