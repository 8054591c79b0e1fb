#include "core/io/mot_writer.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "core/io/fixed_format.h"
#include "core/io/text_file.h"

namespace mocap::io {
namespace {
constexpr int kDecimals = 6;
}  // namespace

absl::StatusOr<std::string> FormatMot(absl::string_view name,
                                      const std::vector<std::string>& column_names,
                                      const std::vector<double>& time_s,
                                      const Eigen::MatrixXd& values_deg) {
  if (values_deg.rows() != static_cast<Eigen::Index>(time_s.size()) ||
      values_deg.cols() != static_cast<Eigen::Index>(column_names.size())) {
    return absl::InvalidArgumentError(
        absl::StrCat("mot ", name, ": values are ", values_deg.rows(), "x", values_deg.cols(),
                     ", expected ", time_s.size(), " times x ", column_names.size(), " columns"));
  }
  for (const std::string& column : column_names) {
    if (column.empty() || column.find_first_of(" \t\r\n") != std::string::npos) {
      return absl::InvalidArgumentError(
          absl::StrCat("mot ", name, ": column name '", column, "' is empty or holds whitespace"));
    }
  }
  std::string text =
      absl::StrCat(name, "\nversion=1\nnRows=", time_s.size(),
                   "\nnColumns=", column_names.size() + 1, "\ninDegrees=yes\nendheader\ntime");
  for (const std::string& column : column_names) absl::StrAppend(&text, "\t", column);
  text += '\n';
  for (size_t k = 0; k < time_s.size(); ++k) {
    text += FormatFixed(time_s[k], kDecimals);
    for (Eigen::Index c = 0; c < values_deg.cols(); ++c) {
      absl::StrAppend(&text, "\t",
                      FormatFixed(values_deg(static_cast<Eigen::Index>(k), c), kDecimals));
    }
    text += '\n';
  }
  return text;
}

absl::Status WriteMot(const std::string& path, const std::vector<std::string>& column_names,
                      const std::vector<double>& time_s, const Eigen::MatrixXd& values_deg) {
  absl::StatusOr<std::string> text = FormatMot(FileStem(path), column_names, time_s, values_deg);
  if (!text.ok()) return text.status();
  return WriteTextFile(path, *text);
}

}  // namespace mocap::io
