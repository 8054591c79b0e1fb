#include "core/io/csv.h"

#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/strip.h"
#include "core/io/column_map.h"
#include "core/io/fixed_format.h"
#include "core/io/median_rate.h"
#include "core/io/text_file.h"
#include "core/skeleton/builtin.h"

namespace mocap::io {
namespace {

constexpr int kDecimals = 6;

// What one column holds: a coordinate (0, 1, 2) or the confidence (3) of a
// joint named in the header.
struct Column {
  std::string joint;
  int component = 0;
};

constexpr const char* kSuffixes[] = {"_x", "_y", "_z", "_confidence"};

// The header after time_s, split into joint + component.
struct Header {
  std::vector<Column> columns;
  std::vector<std::string> joints;   // in order of first appearance
  std::vector<std::string> ignored;  // columns a joint map leaves out (joint "")
  int line = 0;
};

absl::StatusOr<Header> ReadHeader(TextFile& file, const ColumnMap& joint_map) {
  absl::string_view line;
  while (file.NextLine(&line)) {
    if (!absl::StripAsciiWhitespace(line).empty()) break;
  }
  if (file.line_number() == 0 || absl::StripAsciiWhitespace(line).empty()) {
    return file.FileError("empty file");
  }
  absl::ConsumePrefix(&line, "\xEF\xBB\xBF");  // a UTF-8 byte order mark
  Header header;
  header.line = file.line_number();
  std::vector<absl::string_view> names = SplitFields(line, ',');
  if (absl::StripAsciiWhitespace(names[0]) != "time_s") {
    return file.Error(absl::StrCat("the first column must be 'time_s', got '",
                                   absl::StripAsciiWhitespace(names[0]), "'"));
  }
  absl::flat_hash_set<std::string> seen;
  for (size_t i = 1; i < names.size(); ++i) {
    const absl::string_view name = absl::StripAsciiWhitespace(names[i]);
    if (!seen.insert(std::string(name)).second) {
      return file.Error(absl::StrCat("column '", name, "' twice"));
    }
    Column column;
    bool matched = false;
    for (int component = 0; component < 4; ++component) {
      absl::string_view joint = name;
      if (absl::ConsumeSuffix(&joint, kSuffixes[component]) && !joint.empty()) {
        column = {std::string(joint), component};
        matched = true;
        break;
      }
    }
    if (!matched) {
      return file.Error(
          absl::StrCat("column '", name, "' is not <Joint>_x, _y, _z or _confidence"));
    }
    if (!joint_map.empty()) {
      // With a map, the columns it does not name are not joints of the skeleton.
      column.joint = joint_map.JointFor(column.joint);
      if (column.joint.empty()) {
        header.ignored.push_back(std::string(name));
        header.columns.push_back(std::move(column));
        continue;
      }
    }
    bool known = false;
    for (const std::string& joint : header.joints) known = known || joint == column.joint;
    if (!known) header.joints.push_back(column.joint);
    header.columns.push_back(std::move(column));
  }
  if (header.joints.empty()) {
    return file.Error(joint_map.empty()
                          ? "no joint columns after time_s"
                          : absl::StrCat("no column that ", joint_map.path(), " maps to a joint"));
  }
  return header;
}

// The smallest built-in that has every joint the header names (a file may
// hold a subset of a skeleton's joints), or an error naming an unknown joint
// against the closest built-in.
absl::StatusOr<skeleton::Skeleton> InferSkeleton(const TextFile& file, const Header& header) {
  std::optional<skeleton::Skeleton> best, closest;
  int closest_overlap = -1;
  for (const std::string& name : skeleton::BuiltInNames()) {
    absl::StatusOr<skeleton::Skeleton> candidate = skeleton::BuiltIn(name);
    if (!candidate.ok()) return candidate.status();
    int overlap = 0;
    for (const std::string& joint : header.joints) {
      if (candidate->FindJoint(joint) != skeleton::kNoJoint) ++overlap;
    }
    if (overlap == static_cast<int>(header.joints.size())) {
      if (!best || candidate->joint_count() < best->joint_count()) best = *candidate;
    }
    if (overlap > closest_overlap) {
      closest_overlap = overlap;
      closest = *std::move(candidate);
    }
  }
  if (best) return *std::move(best);
  for (const std::string& joint : header.joints) {
    if (closest->FindJoint(joint) == skeleton::kNoJoint) {
      return file.ErrorAt(
          header.line,
          absl::StrCat("unknown joint '", joint,
                       "': the header matches no built-in "
                       "skeleton (closest: ",
                       closest->name(), ", of ", absl::StrJoin(skeleton::BuiltInNames(), ", "),
                       "; --skeleton and --joint_map say what the columns are)"));
    }
  }
  return file.ErrorAt(header.line, "the header matches no built-in skeleton");
}

// A cell that says "no value": empty, or nan in any case.
bool IsMissingCell(absl::string_view field) {
  return field.empty() || absl::EqualsIgnoreCase(field, "nan");
}

absl::StatusOr<motion::Recording> ReadRows(TextFile& file, const Header& header,
                                           skeleton::Skeleton skeleton, double scale_to_m) {
  const int joint_count = skeleton.joint_count();
  // Column -> (joint index or -1 for an ignored column, component). A joint
  // needs all of x, y and z or none (then it is missing in every frame).
  std::vector<std::pair<int, int>> targets;
  std::vector<int> found(joint_count * 4, 0);
  for (const Column& column : header.columns) {
    if (column.joint.empty()) {
      targets.push_back({-1, column.component});
      continue;
    }
    const int j = skeleton.FindJoint(column.joint);
    if (j == skeleton::kNoJoint) {
      return file.ErrorAt(header.line, absl::StrCat("unknown joint '", column.joint, "' (skeleton ",
                                                    skeleton.name(), ")"));
    }
    targets.push_back({j, column.component});
    found[j * 4 + column.component] = 1;
  }
  std::vector<bool> absent(joint_count, false);
  for (int j = 0; j < joint_count; ++j) {
    const int axes = found[j * 4] + found[j * 4 + 1] + found[j * 4 + 2];
    if (axes == 0) {
      absent[j] = true;
      continue;
    }
    for (int component = 0; component < 3; ++component) {
      if (!found[j * 4 + component]) {
        return file.ErrorAt(
            header.line, absl::StrCat("no column '", skeleton.joint_names()[j],
                                      kSuffixes[component], "' (skeleton ", skeleton.name(), ")"));
      }
    }
  }
  const size_t field_count = header.columns.size() + 1;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  motion::Recording recording;
  recording.source = file.path();
  if (!header.ignored.empty()) {
    recording.warnings.push_back(absl::StrCat(
        file.path(), ":", header.line, ": ignored ", header.ignored.size(),
        " column(s) the joint map does not name, e.g. '", header.ignored.front(), "'"));
  }
  absl::string_view line;
  std::vector<bool> missing(joint_count);
  while (file.NextLine(&line)) {
    if (absl::StripAsciiWhitespace(line).empty()) continue;
    std::vector<absl::string_view> fields = SplitFields(line, ',');
    if (fields.size() < field_count && !recording.frames.empty() && file.RestIsBlank()) {
      recording.warnings.push_back(
          absl::StrCat(file.path(), ":", file.line_number(), ": the last frame is cut off (",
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
      return file.Error(absl::StrCat("'", time_field, "' is not a number (time_s)"));
    }
    motion::Frame frame = motion::Frame::Zero(joint_count, std::llround(time_s * 1e6));
    if (!recording.frames.empty() &&
        frame.capture_time_us <= recording.frames.back().capture_time_us) {
      return file.Error(absl::StrCat("time ", time_field, " s does not increase"));
    }
    missing.assign(joint_count, false);
    for (size_t i = 1; i < field_count; ++i) {
      const auto [j, component] = targets[i - 1];
      if (j < 0) continue;
      const absl::string_view field = absl::StripAsciiWhitespace(fields[i]);
      if (IsMissingCell(field)) {
        if (component == 3) {
          frame.confidence[j] = 0.0;
        } else {
          missing[j] = true;
        }
        continue;
      }
      double value = 0.0;
      if (!ParseFiniteDouble(field, &value)) {
        return file.Error(absl::StrCat("'", field, "' is not a number (",
                                       header.columns[i - 1].joint,
                                       kSuffixes[header.columns[i - 1].component], ")"));
      }
      if (component == 3) {
        if (value < 0.0 || value > 1.0) {
          return file.Error(absl::StrCat("confidence ", field, " of '", header.columns[i - 1].joint,
                                         "' is outside [0, 1]"));
        }
        frame.confidence[j] = value;
      } else {
        frame.positions_m(component, j) = value * scale_to_m;
      }
    }
    for (int j = 0; j < joint_count; ++j) {
      if (missing[j] || absent[j]) {
        frame.positions_m.col(j).setConstant(kNaN);
        frame.confidence[j] = 0.0;
      }
    }
    recording.frames.push_back(std::move(frame));
  }
  if (recording.frames.empty()) return file.FileError("no rows after the header");
  recording.nominal_rate_hz = MedianRateHz(recording.frames);
  recording.skeleton = std::move(skeleton);
  return recording;
}

}  // namespace

absl::Status CsvReadOptions::Validate() const {
  if (!std::isfinite(scale_to_m) || scale_to_m <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("scale_to_m must be > 0, got ", scale_to_m));
  }
  if (skeleton.empty()) return absl::OkStatus();
  absl::StatusOr<skeleton::Skeleton> built_in = skeleton::BuiltIn(skeleton);
  if (!built_in.ok()) return absl::InvalidArgumentError(built_in.status().message());
  return absl::OkStatus();
}

absl::StatusOr<motion::Recording> ReadCsv(const std::string& path, const CsvReadOptions& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  absl::StatusOr<TextFile> file = TextFile::Read(path);
  if (!file.ok()) return file.status();
  absl::StatusOr<Header> header = ReadHeader(*file, options.joint_map);
  if (!header.ok()) return header.status();
  absl::StatusOr<skeleton::Skeleton> skeleton = options.skeleton.empty()
                                                    ? InferSkeleton(*file, *header)
                                                    : skeleton::BuiltIn(options.skeleton);
  if (!skeleton.ok() && !options.joint_map.empty()) {
    // Name the map's line when it is the map that names no built-in joint.
    for (const ColumnMap::Entry& entry : options.joint_map.entries()) {
      bool known = false;
      for (const std::string& name : skeleton::BuiltInNames()) {
        known = known || skeleton::BuiltIn(name)->FindJoint(entry.joint) != skeleton::kNoJoint;
      }
      if (!known) {
        return absl::InvalidArgumentError(
            absl::StrCat(options.joint_map.path(), ":", entry.line, ": joint '", entry.joint,
                         "' is not a joint of any built-in skeleton (see mocap-refine skeletons)"));
      }
    }
  }
  if (!skeleton.ok()) return skeleton.status();
  if (absl::Status checked = options.joint_map.CheckJoints(*skeleton); !checked.ok())
    return checked;
  return ReadRows(*file, *header, *std::move(skeleton), options.scale_to_m);
}

absl::StatusOr<motion::Recording> ReadCsv(const std::string& path,
                                          const skeleton::Skeleton& skeleton) {
  absl::StatusOr<TextFile> file = TextFile::Read(path);
  if (!file.ok()) return file.status();
  absl::StatusOr<Header> header = ReadHeader(*file, ColumnMap());
  if (!header.ok()) return header.status();
  return ReadRows(*file, *header, skeleton, 1.0);
}

namespace {

std::string CsvHeader(const std::vector<std::string>& joints, const CsvWriteOptions& options) {
  std::string text = "time_s";
  for (const std::string& joint : joints)
    absl::StrAppend(&text, ",", joint, "_x,", joint, "_y,", joint, "_z");
  if (options.write_confidence) {
    for (const std::string& joint : joints) absl::StrAppend(&text, ",", joint, "_confidence");
  }
  text += '\n';
  return text;
}

void AppendCsvRow(const motion::Frame& frame, int joint_count, const CsvWriteOptions& options,
                  std::string& text) {
  constexpr double kMissing = std::numeric_limits<double>::quiet_NaN();
  text += FormatSecondsFromUs(frame.capture_time_us);
  for (int j = 0; j < joint_count; ++j) {
    for (int component = 0; component < 3; ++component) {
      const double value =
          j < frame.positions_m.cols() ? frame.positions_m(component, j) : kMissing;
      absl::StrAppend(&text, ",", FormatFixed(value, kDecimals));
    }
  }
  if (options.write_confidence) {
    for (int j = 0; j < joint_count; ++j) {
      const double value = j < frame.confidence.size() ? frame.confidence[j] : kMissing;
      absl::StrAppend(&text, ",", FormatFixed(value, kDecimals));
    }
  }
  text += '\n';
}

// Rows are formatted into a buffer that goes to the file each time it
// passes this size.
constexpr size_t kWriteChunkBytes = 1 << 20;

}  // namespace

std::string FormatCsv(const motion::Recording& recording, const CsvWriteOptions& options) {
  const std::vector<std::string>& joints = recording.skeleton.joint_names();
  std::string text = CsvHeader(joints, options);
  for (const motion::Frame& frame : recording.frames) {
    AppendCsvRow(frame, static_cast<int>(joints.size()), options, text);
  }
  return text;
}

absl::Status WriteCsv(const std::string& path, const skeleton::Skeleton& skeleton, int frame_count,
                      const motion::FrameSource& frame_at, const CsvWriteOptions& options) {
  absl::StatusOr<TextFileWriter> writer = TextFileWriter::Open(path);
  if (!writer.ok()) return writer.status();
  const std::vector<std::string>& joints = skeleton.joint_names();
  std::string chunk = CsvHeader(joints, options);
  for (int k = 0; k < frame_count; ++k) {
    AppendCsvRow(frame_at(k), static_cast<int>(joints.size()), options, chunk);
    if (chunk.size() >= kWriteChunkBytes) {
      if (absl::Status appended = writer->Append(chunk); !appended.ok()) return appended;
      chunk.clear();
    }
  }
  if (absl::Status appended = writer->Append(chunk); !appended.ok()) return appended;
  return writer->Commit();
}

absl::Status WriteCsv(const std::string& path, const motion::Recording& recording,
                      const CsvWriteOptions& options) {
  return WriteCsv(
      path, recording.skeleton, recording.frame_count(),
      [&recording](int k) -> const motion::Frame& { return recording.frames[k]; }, options);
}

absl::Status WriteTable(const std::string& path, const std::vector<std::string>& column_names,
                        const std::vector<double>& time_s, const Eigen::MatrixXd& values) {
  if (values.rows() != static_cast<Eigen::Index>(time_s.size()) ||
      values.cols() != static_cast<Eigen::Index>(column_names.size())) {
    return absl::InvalidArgumentError(
        absl::StrCat("WriteTable ", path, ": values are ", values.rows(), "x", values.cols(),
                     ", expected ", time_s.size(), " times x ", column_names.size(), " columns"));
  }
  std::string text = "time_s";
  for (const std::string& name : column_names) {
    if (name.find_first_of(",\r\n") != std::string::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat("WriteTable ", path, ": column name '", name, "' holds a separator"));
    }
    absl::StrAppend(&text, ",", name);
  }
  text += '\n';
  for (size_t k = 0; k < time_s.size(); ++k) {
    text += FormatFixed(time_s[k], kDecimals);
    for (Eigen::Index c = 0; c < values.cols(); ++c) {
      absl::StrAppend(&text, ",", FormatFixed(values(static_cast<Eigen::Index>(k), c), kDecimals));
    }
    text += '\n';
  }
  return WriteTextFile(path, text);
}

}  // namespace mocap::io
