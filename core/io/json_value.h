// JsonValue: a parsed JSON document (RFC 8259), for the readers of JSON
// capture files (Azure Kinect Body Tracking). Every value keeps the 1-based
// line it starts on, so a reader's errors can say "PATH:LINE: problem".
//
// Parsing is strict (no comments, no trailing commas), bounded in nesting
// depth (kMaxJsonDepth), and refuses numbers that overflow a double. String
// escapes are decoded (\uXXXX to UTF-8, surrogate pairs joined).
//
//   absl::StatusOr<JsonValue> doc = ParseJson(text, "body.json");
//   const JsonValue* frames = doc->Find("frames");     // nullptr when absent
//   if (frames != nullptr && frames->is_array()) frames->items().size();
#ifndef MOCAP_CORE_IO_JSON_VALUE_H_
#define MOCAP_CORE_IO_JSON_VALUE_H_

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace mocap::io {

inline constexpr int kMaxJsonDepth = 64;

class JsonValue final {
 public:
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject };

  JsonValue() = default;

  Type type() const { return type_; }
  bool is_number() const { return type_ == Type::kNumber; }
  bool is_string() const { return type_ == Type::kString; }
  bool is_array() const { return type_ == Type::kArray; }
  bool is_object() const { return type_ == Type::kObject; }
  int line() const { return line_; }

  double number() const { return number_; }                       // kNumber (also kBool: 0/1)
  const std::string& string() const { return text_; }             // kString
  const std::vector<JsonValue>& items() const { return items_; }  // kArray
  const std::vector<std::pair<std::string, JsonValue>>& members() const { return members_; }
  // The member's value (the first of that key) of an object; nullptr otherwise.
  const JsonValue* Find(absl::string_view key) const;

  // A short name of the type for messages: "null", "a number", "an array", ...
  std::string TypeName() const;

 private:
  friend class JsonParser;
  Type type_ = Type::kNull;
  int line_ = 0;
  double number_ = 0.0;
  std::string text_;
  std::vector<JsonValue> items_;
  std::vector<std::pair<std::string, JsonValue>> members_;
};

// INVALID_ARGUMENT "ORIGIN:LINE: problem" for anything that is not one JSON value.
absl::StatusOr<JsonValue> ParseJson(absl::string_view text, absl::string_view origin);

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_JSON_VALUE_H_
