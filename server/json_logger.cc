#include "server/json_logger.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "core/io/json_string.h"

namespace mocap::server {

std::string LogValue::Bounded(absl::string_view text) {
  if (text.size() <= kMaxLogStringBytes) return std::string(text);
  size_t cut = kMaxLogStringBytes;
  // 10xxxxxx is a continuation byte: back up to the start of its sequence.
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0u) == 0x80u) --cut;
  return absl::StrCat(text.substr(0, cut), "... (", text.size(), " bytes)");
}

void LogValue::AppendJson(std::string& out) const {
  if (const auto* text = std::get_if<std::string>(&value_)) {
    io::AppendJsonString(*text, out);
  } else if (const auto* integer = std::get_if<int64_t>(&value_)) {
    absl::StrAppend(&out, *integer);
  } else if (const auto* real = std::get_if<double>(&value_)) {
    if (std::isfinite(*real)) {
      absl::StrAppendFormat(&out, "%.9g", *real);  // enough for logs
    } else {
      out += "null";
    }
  } else {
    out += std::get<bool>(value_) ? "true" : "false";
  }
}

JsonLogger::JsonLogger(std::FILE* file) : file_(file) {}

JsonLogger::JsonLogger(std::function<void(const std::string&)> sink) : sink_(std::move(sink)) {}

std::string JsonLogger::Format(absl::string_view time, absl::string_view level,
                               absl::string_view event, absl::string_view session_id,
                               std::initializer_list<LogField> fields) {
  std::string line = "{\"time\":";
  io::AppendJsonString(time, line);
  line += ",\"level\":";
  io::AppendJsonString(level, line);
  line += ",\"event\":";
  io::AppendJsonString(event, line);
  if (!session_id.empty()) {
    line += ",\"session\":";
    io::AppendJsonString(session_id, line);
  }
  for (const LogField& field : fields) {
    line.push_back(',');
    io::AppendJsonString(field.first, line);
    line.push_back(':');
    field.second.AppendJson(line);
  }
  line.push_back('}');
  return line;
}

void JsonLogger::Write(absl::string_view level, absl::string_view event,
                       absl::string_view session_id, std::initializer_list<LogField> fields) {
  const std::string time =
      absl::FormatTime("%Y-%m-%dT%H:%M:%E6SZ", absl::Now(), absl::UTCTimeZone());
  std::string line = Format(time, level, event, session_id, fields);
  absl::MutexLock lock(&mutex_);
  if (sink_) {
    sink_(line);
  } else if (file_ != nullptr) {
    line.push_back('\n');
    std::fwrite(line.data(), 1, line.size(), file_);
    std::fflush(file_);
  }
}

void JsonLogger::Info(absl::string_view event, absl::string_view session_id,
                      std::initializer_list<LogField> fields) {
  Write("info", event, session_id, fields);
}

void JsonLogger::Warning(absl::string_view event, absl::string_view session_id,
                         std::initializer_list<LogField> fields) {
  Write("warning", event, session_id, fields);
}

void JsonLogger::Error(absl::string_view event, absl::string_view session_id,
                       std::initializer_list<LogField> fields) {
  Write("error", event, session_id, fields);
}

}  // namespace mocap::server
