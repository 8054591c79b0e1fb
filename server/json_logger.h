// JsonLogger: structured logs, one JSON object per line.
//
//   {"time":"2024-05-01T12:00:00.123456Z","level":"info","event":"session_opened",
//    "session":"s-3","method":"tkf","frames":0}
//
// time is UTC (RFC 3339, microseconds), level one of info/warning/error,
// event a fixed snake_case name, session the server's session id (omitted
// when empty), then the event's fields in the order given. Strings are
// escaped per RFC 8259; a non-finite number is written as null. Each line is
// written with one call under a mutex, so lines never interleave. Secrets
// (tokens, keys) are never passed in. A string value longer than
// kMaxLogStringBytes is cut there (at a UTF-8 boundary) and ends in
// "... (N bytes)": values may quote what a client sent.
//
//   JsonLogger log(stderr);
//   log.Info("server_started", "", {{"listen", "127.0.0.1:50051"}, {"workers", 2}});
#ifndef MOCAP_SERVER_JSON_LOGGER_H_
#define MOCAP_SERVER_JSON_LOGGER_H_

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <initializer_list>
#include <string>
#include <utility>
#include <variant>

#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"

namespace mocap::server {

inline constexpr size_t kMaxLogStringBytes = 1024;

// One field value of a log line.
class LogValue final {
 public:
  LogValue(absl::string_view text) : value_(Bounded(text)) {}        // NOLINT: implicit by design
  LogValue(const char* text) : value_(Bounded(text)) {}              // NOLINT
  LogValue(const std::string& text) : value_(Bounded(text)) {}       // NOLINT
  LogValue(int value) : value_(static_cast<int64_t>(value)) {}       // NOLINT
  LogValue(int64_t value) : value_(value) {}                         // NOLINT
  LogValue(uint64_t value) : value_(static_cast<int64_t>(value)) {}  // NOLINT
  LogValue(uint32_t value) : value_(static_cast<int64_t>(value)) {}  // NOLINT
  LogValue(double value) : value_(value) {}                          // NOLINT
  LogValue(bool value) : value_(value) {}                            // NOLINT

  // Appends the JSON text of the value.
  void AppendJson(std::string& out) const;

 private:
  // text, cut to kMaxLogStringBytes as the header says.
  static std::string Bounded(absl::string_view text);

  std::variant<std::string, int64_t, double, bool> value_;
};

using LogField = std::pair<absl::string_view, LogValue>;

class JsonLogger final {
 public:
  // Not copyable or movable (holds the mutex every line goes through).
  JsonLogger(const JsonLogger&) = delete;
  JsonLogger& operator=(const JsonLogger&) = delete;

  // Lines go to file (not owned; stderr in the server).
  explicit JsonLogger(std::FILE* file);
  // Lines (without the newline) go to sink; for tests.
  explicit JsonLogger(std::function<void(const std::string& line)> sink);

  void Info(absl::string_view event, absl::string_view session_id,
            std::initializer_list<LogField> fields = {});
  void Warning(absl::string_view event, absl::string_view session_id,
               std::initializer_list<LogField> fields = {});
  void Error(absl::string_view event, absl::string_view session_id,
             std::initializer_list<LogField> fields = {});

  // The JSON line (no newline) Info/Warning/Error would write.
  static std::string Format(absl::string_view time, absl::string_view level,
                            absl::string_view event, absl::string_view session_id,
                            std::initializer_list<LogField> fields);

 private:
  void Write(absl::string_view level, absl::string_view event, absl::string_view session_id,
             std::initializer_list<LogField> fields);

  std::FILE* const file_ = nullptr;
  const std::function<void(const std::string&)> sink_;
  absl::Mutex mutex_;
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_JSON_LOGGER_H_
