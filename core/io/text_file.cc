#include "core/io/text_file.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace mocap::io {

absl::StatusOr<TextFile> TextFile::Read(const std::string& path) {
  std::FILE* stream = std::fopen(path.c_str(), "rb");
  if (stream == nullptr) {
    const int error = errno;
    return absl::ErrnoToStatus(error, absl::StrCat("cannot open '", path, "'"));
  }
  std::string text;
  // The size up front: growing by doubling would hold up to twice the file.
  struct stat info;
  if (::fstat(::fileno(stream), &info) == 0 && S_ISREG(info.st_mode) && info.st_size > 0) {
    text.reserve(static_cast<size_t>(info.st_size));
  }
  char buffer[1 << 16];
  size_t count = 0;
  while ((count = std::fread(buffer, 1, sizeof(buffer), stream)) > 0) text.append(buffer, count);
  const bool failed = std::ferror(stream) != 0;
  const int error = errno;
  std::fclose(stream);
  if (failed) return absl::ErrnoToStatus(error, absl::StrCat("cannot read '", path, "'"));
  return FromString(path, std::move(text));
}

TextFile TextFile::FromString(std::string path, std::string text) {
  TextFile file;
  file.path_ = std::move(path);
  file.text_ = std::move(text);
  return file;
}

bool TextFile::NextLine(absl::string_view* line) {
  if (position_ >= text_.size()) return false;
  size_t end = text_.find('\n', position_);
  const size_t next = end == std::string::npos ? text_.size() : end + 1;
  if (end == std::string::npos) end = text_.size();
  size_t stop = end;
  if (stop > position_ && text_[stop - 1] == '\r') --stop;
  *line = absl::string_view(text_).substr(position_, stop - position_);
  previous_position_ = position_;
  position_ = next;
  ++line_number_;
  return true;
}

void TextFile::UnreadLine() {
  if (position_ == previous_position_) return;
  position_ = previous_position_;
  --line_number_;
}

bool TextFile::IsBlank() const {
  for (char c : text_) {
    if (!absl::ascii_isspace(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

bool TextFile::RestIsBlank() const {
  for (size_t i = position_; i < text_.size(); ++i) {
    if (!absl::ascii_isspace(static_cast<unsigned char>(text_[i]))) return false;
  }
  return true;
}

absl::Status TextFile::Error(absl::string_view message) const {
  return ErrorAt(line_number_, message);
}

absl::Status TextFile::ErrorAt(int line, absl::string_view message) const {
  return absl::InvalidArgumentError(absl::StrCat(path_, ":", line, ": ", message));
}

absl::Status TextFile::FileError(absl::string_view message) const {
  return absl::InvalidArgumentError(absl::StrCat(path_, ": ", message));
}

std::vector<absl::string_view> SplitWhitespace(absl::string_view line) {
  return absl::StrSplit(line, absl::ByAnyChar(" \t\r\v\f"), absl::SkipEmpty());
}

std::vector<absl::string_view> SplitFields(absl::string_view line, char separator) {
  return absl::StrSplit(line, separator);
}

bool ParseFiniteDouble(absl::string_view token, double* value) {
  double parsed = 0.0;
  if (!absl::SimpleAtod(token, &parsed) || !std::isfinite(parsed)) return false;
  *value = parsed;
  return true;
}

bool ParseInt(absl::string_view token, int* value) { return absl::SimpleAtoi(token, value); }

absl::Status WriteTextFile(const std::string& path, absl::string_view text) {
  // A regular file (or none yet) is written beside itself and renamed over,
  // so a reader never sees half a file and a failed write leaves nothing
  // under the name; a device or pipe (/dev/stdout) is written in place.
  struct stat existing;
  const bool in_place = ::stat(path.c_str(), &existing) == 0 && !S_ISREG(existing.st_mode);
  const std::string temporary =
      in_place ? path : absl::StrCat(path, ".tmp-", static_cast<long>(::getpid()));
  std::FILE* stream = std::fopen(temporary.c_str(), "wb");
  if (stream == nullptr) {
    const int error = errno;
    return absl::ErrnoToStatus(error, absl::StrCat("cannot open '", path, "' for writing"));
  }
  const size_t written = std::fwrite(text.data(), 1, text.size(), stream);
  int error = errno;
  bool failed = written != text.size();
  if (std::fclose(stream) != 0) {
    if (!failed) error = errno;
    failed = true;
  }
  if (!failed && !in_place && std::rename(temporary.c_str(), path.c_str()) != 0) {
    error = errno;
    failed = true;
  }
  if (failed) {
    if (!in_place) std::remove(temporary.c_str());
    return absl::ErrnoToStatus(error, absl::StrCat("cannot write '", path, "'"));
  }
  return absl::OkStatus();
}

std::string FileStem(absl::string_view path) {
  const size_t slash = path.find_last_of('/');
  if (slash != absl::string_view::npos) path.remove_prefix(slash + 1);
  const size_t dot = path.find_last_of('.');
  if (dot != absl::string_view::npos && dot > 0) path = path.substr(0, dot);
  return std::string(path);
}

}  // namespace mocap::io
