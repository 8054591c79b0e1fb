// TextFile: a whole text file read into memory and handed out line by line,
// with the 1-based line number that every reader's error message names.
//
// The readers of this folder share it: one read of the file (a 2 MB AMC takes
// one std::string), lines without their "\n" or "\r\n", whitespace or comma
// splitting, and numbers through absl::SimpleAtod that refuse nan and inf.
// Errors read "PATH:LINE: problem", INVALID_ARGUMENT; a missing file is
// NOT_FOUND.
//
//   absl::StatusOr<TextFile> file = TextFile::Read("02_01_walk.amc");
//   absl::string_view line;
//   while (file->NextLine(&line)) { /* file->Error("bad") -> "02_01_walk.amc:17: bad" */ }
#ifndef MOCAP_CORE_IO_TEXT_FILE_H_
#define MOCAP_CORE_IO_TEXT_FILE_H_

#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace mocap::io {

class TextFile final {
 public:
  // Copyable and movable value type.
  TextFile() = default;

  // Reads the file. The operating system's error as absl::ErrnoToStatus maps
  // it otherwise: NOT_FOUND when it does not exist, PERMISSION_DENIED, ...
  static absl::StatusOr<TextFile> Read(const std::string& path);

  // A file of this text (for tests and in-memory sources); path names it in errors.
  static TextFile FromString(std::string path, std::string text);

  // The next line without its "\n" or "\r\n" (the last line may have none);
  // false at the end. The view stays valid while *this lives.
  bool NextLine(absl::string_view* line);

  // Steps back one line, so that the next NextLine returns the same line again.
  // Only one step back between two NextLine calls.
  void UnreadLine();

  // Number of the line NextLine returned last (1-based; 0 before the first).
  int line_number() const { return line_number_; }
  const std::string& path() const { return path_; }
  // True when the file holds nothing but whitespace.
  bool IsBlank() const;
  // True when nothing but whitespace follows the line NextLine returned last:
  // that line was the file's last (how the readers tell a cut-off last frame).
  bool RestIsBlank() const;

  // INVALID_ARGUMENT "PATH:LINE: message" for the current line, or for `line`.
  absl::Status Error(absl::string_view message) const;
  absl::Status ErrorAt(int line, absl::string_view message) const;
  // INVALID_ARGUMENT "PATH: message", for problems of the file as a whole.
  absl::Status FileError(absl::string_view message) const;

 private:
  std::string path_;
  std::string text_;
  size_t position_ = 0;
  size_t previous_position_ = 0;
  int line_number_ = 0;
};

// The whitespace-separated (space, tab) tokens of a line.
std::vector<absl::string_view> SplitWhitespace(absl::string_view line);

// The fields of a line split at every `separator` (empty fields kept).
std::vector<absl::string_view> SplitFields(absl::string_view line, char separator);

// Parses a finite decimal number; false for anything else, nan and inf included.
bool ParseFiniteDouble(absl::string_view token, double* value);

// Parses a decimal integer; false for anything else.
bool ParseInt(absl::string_view token, int* value);

// A file written piece by piece and replaced whole: Open writes into a
// temporary file beside the path, Commit renames it over the path, so nothing
// partial ever stands under the name (a device such as /dev/stdout is
// written in place); a writer destroyed without Commit removes its temporary
// file. For outputs too large to format into one string first. Errors are
// the operating system's as absl::ErrnoToStatus maps them (NOT_FOUND for a
// missing folder, ...), naming the path.
//
//   absl::StatusOr<TextFileWriter> out = TextFileWriter::Open("walk.csv");
//   for (...) if (absl::Status s = out->Append(row); !s.ok()) return s;
//   return out->Commit();
class TextFileWriter final {
 public:
  static absl::StatusOr<TextFileWriter> Open(const std::string& path);
  TextFileWriter(TextFileWriter&& other) noexcept;
  TextFileWriter& operator=(TextFileWriter&& other) noexcept;
  TextFileWriter(const TextFileWriter&) = delete;
  TextFileWriter& operator=(const TextFileWriter&) = delete;
  ~TextFileWriter();

  // Appends text (buffered); after a failed Append every later call fails too.
  absl::Status Append(absl::string_view text);
  // Closes the file and puts it under its name; once.
  absl::Status Commit();

 private:
  TextFileWriter(std::string path, std::string temporary, bool in_place, std::FILE* stream);
  absl::Status Fail(int error);
  void Abandon();

  std::string path_;
  std::string temporary_;
  bool in_place_ = false;
  std::FILE* stream_ = nullptr;
  int error_ = 0;  // the first failure's errno (0: none)
};

// Writes text to a file, replacing it, as TextFileWriter does.
absl::Status WriteTextFile(const std::string& path, absl::string_view text);

// The file name without directories and without its last extension:
// "a/b/02_01.amc" -> "02_01".
std::string FileStem(absl::string_view path);

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_TEXT_FILE_H_
