// JSON string literals: the one escaping used by every JSON the project
// writes (the CLI's reports, the server's log lines).
//
// RFC 8259 §7: a string is quoted; '"' and '\' are escaped with a backslash,
// \n \r \t by their short forms, every other control character below U+0020
// as \u00XX; all other bytes, UTF-8 included, pass through unchanged.
//
//   std::string line;
//   io::AppendJsonString("say \"hi\"\n", line);   // line == R"("say \"hi\"\n")"
//   std::string quoted = io::JsonString("a\\b");   // R"("a\\b")"
#ifndef MOCAP_CORE_IO_JSON_STRING_H_
#define MOCAP_CORE_IO_JSON_STRING_H_

#include <string>

#include "absl/strings/string_view.h"

namespace mocap::io {

// Appends `text` as a quoted, escaped JSON string to `out`.
void AppendJsonString(absl::string_view text, std::string& out);

// `text` as a quoted, escaped JSON string.
std::string JsonString(absl::string_view text);

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_JSON_STRING_H_
