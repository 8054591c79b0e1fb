// Comma-separated joint positions: one row per frame, the format the command
// line client reads and writes and that spreadsheets open.
//
//   time_s,Hips_x,Hips_y,Hips_z,LeftUpLeg_x,...,Hips_confidence,LeftUpLeg_confidence,...
//   0.000000,0.587911,0.942887,-1.698960,...,1.000000,1.000000,...
//
// time_s is the capture time in seconds (to the microsecond), positions are
// metres (or CsvReadOptions::scale_to_m), confidences in [0, 1] and optional
// (1 when absent). A reader takes the columns in any order after time_s; it
// needs the skeleton: by name (CsvReadOptions::skeleton), passed in, or
// inferred as the smallest built-in that has every joint the header names.
// A joint is missing (confidence 0, position NaN) in a frame where one of its
// cells is blank or `nan`, and in every frame when it has no columns: a file
// may hold a subset of the skeleton's joints. A last row cut short (fewer
// fields, nothing after it) is dropped with a warning in Recording::warnings. The writer is
// byte-deterministic: fixed
// "%.6f", the time printed from integer microseconds, "-0.000000" as
// "0.000000". The nominal rate of a read recording is 1 / median Δt.
//
//   absl::Status written = WriteCsv("walk.csv", walk);
//   absl::StatusOr<motion::Recording> again = ReadCsv("walk.csv");  // infers cmu21
//   absl::Status angles = WriteTable("angles.csv", {"left_knee_flexion"}, times_s, degrees);
#ifndef MOCAP_CORE_IO_CSV_H_
#define MOCAP_CORE_IO_CSV_H_

#include <string>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/io/column_map.h"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"

namespace mocap::io {

struct CsvReadOptions {
  // Built-in skeleton (core/skeleton/builtin.h) the columns name; empty: the
  // smallest built-in that has every joint the header names.
  std::string skeleton;
  double scale_to_m = 1.0;  // metres per unit of the positions (--units cm: 0.01)
  // Column prefix -> joint; when given, columns it does not name are ignored
  // (with a warning) and its joints must be the skeleton's.
  ColumnMap joint_map;

  // INVALID_ARGUMENT unless skeleton is empty or a built-in name and scale_to_m > 0.
  absl::Status Validate() const;
};

struct CsvWriteOptions {
  bool write_confidence = true;  // add one <Joint>_confidence column per joint
};

// Reads joint positions. NOT_FOUND for a missing file; INVALID_ARGUMENT
// "PATH:LINE: problem" for an empty file, a header without time_s first, a
// column not <Joint>_x/_y/_z/_confidence, an unknown joint (named), a joint
// without all three coordinates, a row with the wrong field count, a
// non-number (other than blank or nan) or inf, a confidence outside [0, 1],
// or times not increasing.
absl::StatusOr<motion::Recording> ReadCsv(const std::string& path,
                                          const CsvReadOptions& options = {});
// The same with the skeleton given (any skeleton, e.g. a full ASF one).
absl::StatusOr<motion::Recording> ReadCsv(const std::string& path,
                                          const skeleton::Skeleton& skeleton);

// The CSV text of a recording, as WriteCsv writes it.
std::string FormatCsv(const motion::Recording& recording, const CsvWriteOptions& options = {});
// Writes FormatCsv(recording) to path, a megabyte at a time (the whole text
// is never held), replacing it as WriteTextFile does; the operating system's
// error otherwise.
absl::Status WriteCsv(const std::string& path, const motion::Recording& recording,
                      const CsvWriteOptions& options = {});
// The same for frame_count frames of a skeleton handed over one at a time.
absl::Status WriteCsv(const std::string& path, const skeleton::Skeleton& skeleton, int frame_count,
                      const motion::FrameSource& frame_at, const CsvWriteOptions& options = {});

// Writes a table of per-frame values (e.g. joint angles in degrees):
// "time_s,<column 0>,<column 1>,..." then one row per time, "%.6f", nan as
// "nan". values is time_s.size() × column_names.size(); INVALID_ARGUMENT
// when the sizes disagree or a column name holds a comma or a line break.
absl::Status WriteTable(const std::string& path, const std::vector<std::string>& column_names,
                        const std::vector<double>& time_s, const Eigen::MatrixXd& values);

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_CSV_H_
