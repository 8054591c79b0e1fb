#include "core/io/json_value.h"

#include <cmath>
#include <cstdint>
#include <string>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace mocap::io {

const JsonValue* JsonValue::Find(absl::string_view key) const {
  if (type_ != Type::kObject) return nullptr;
  for (const auto& member : members_) {
    if (member.first == key) return &member.second;
  }
  return nullptr;
}

std::string JsonValue::TypeName() const {
  switch (type_) {
    case Type::kNull:
      return "null";
    case Type::kBool:
      return "a boolean";
    case Type::kNumber:
      return "a number";
    case Type::kString:
      return "a string";
    case Type::kArray:
      return "an array";
    case Type::kObject:
      return "an object";
  }
  return "?";
}

class JsonParser final {
 public:
  JsonParser(absl::string_view text, absl::string_view origin) : text_(text), origin_(origin) {}

  absl::StatusOr<JsonValue> Parse() {
    JsonValue value;
    if (absl::Status status = Value(value, 0); !status.ok()) return status;
    SkipSpace();
    if (at_ < text_.size()) return Error("text after the JSON value");
    return value;
  }

 private:
  absl::Status Error(absl::string_view problem) const {
    return absl::InvalidArgumentError(absl::StrCat(origin_, ":", line_, ": ", problem));
  }

  void SkipSpace() {
    while (at_ < text_.size()) {
      const char c = text_[at_];
      if (c == '\n') {
        ++line_;
      } else if (c != ' ' && c != '\t' && c != '\r') {
        break;
      }
      ++at_;
    }
  }

  bool Consume(absl::string_view word) {
    if (text_.substr(at_, word.size()) != word) return false;
    at_ += word.size();
    return true;
  }

  absl::Status Value(JsonValue& out, int depth) {
    if (depth > kMaxJsonDepth) return Error("nesting deeper than 64 levels");
    SkipSpace();
    out.line_ = line_;
    if (at_ >= text_.size()) return Error("the text ends where a value was expected");
    const char c = text_[at_];
    if (c == '{') return Object(out, depth);
    if (c == '[') return Array(out, depth);
    if (c == '"') {
      out.type_ = JsonValue::Type::kString;
      return String(out.text_);
    }
    if (Consume("true")) {
      out.type_ = JsonValue::Type::kBool;
      out.number_ = 1.0;
      return absl::OkStatus();
    }
    if (Consume("false")) {
      out.type_ = JsonValue::Type::kBool;
      return absl::OkStatus();
    }
    if (Consume("null")) return absl::OkStatus();
    if (c == '-' || absl::ascii_isdigit(static_cast<unsigned char>(c))) return Number(out);
    return Error(absl::StrCat("unexpected character '", std::string(1, c), "'"));
  }

  absl::Status Number(JsonValue& out) {
    const size_t start = at_;
    if (text_[at_] == '-') ++at_;
    while (at_ < text_.size() &&
           (absl::ascii_isdigit(static_cast<unsigned char>(text_[at_])) || text_[at_] == '.' ||
            text_[at_] == 'e' || text_[at_] == 'E' || text_[at_] == '+' || text_[at_] == '-')) {
      ++at_;
    }
    const absl::string_view token = text_.substr(start, at_ - start);
    double value = 0.0;
    if (!absl::SimpleAtod(token, &value) || !std::isfinite(value)) {
      return Error(absl::StrCat("'", token, "' is not a finite number"));
    }
    out.type_ = JsonValue::Type::kNumber;
    out.number_ = value;
    return absl::OkStatus();
  }

  static void AppendUtf8(uint32_t code, std::string& out) {
    if (code < 0x80) {
      out += static_cast<char>(code);
    } else if (code < 0x800) {
      out += static_cast<char>(0xC0 | (code >> 6));
      out += static_cast<char>(0x80 | (code & 0x3F));
    } else if (code < 0x10000) {
      out += static_cast<char>(0xE0 | (code >> 12));
      out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (code & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (code >> 18));
      out += static_cast<char>(0x80 | ((code >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (code & 0x3F));
    }
  }

  absl::Status Hex4(uint32_t& code) {
    if (at_ + 4 > text_.size()) return Error("\\u needs four hex digits");
    code = 0;
    for (int i = 0; i < 4; ++i) {
      const char h = text_[at_++];
      code <<= 4;
      if (h >= '0' && h <= '9') {
        code |= static_cast<uint32_t>(h - '0');
      } else if (h >= 'a' && h <= 'f') {
        code |= static_cast<uint32_t>(h - 'a' + 10);
      } else if (h >= 'A' && h <= 'F') {
        code |= static_cast<uint32_t>(h - 'A' + 10);
      } else {
        return Error("\\u needs four hex digits");
      }
    }
    return absl::OkStatus();
  }

  absl::Status String(std::string& out) {
    ++at_;  // the opening quote
    while (true) {
      if (at_ >= text_.size()) return Error("the text ends inside a string");
      const char c = text_[at_++];
      if (c == '"') return absl::OkStatus();
      if (static_cast<unsigned char>(c) < 0x20) return Error("a control character inside a string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (at_ >= text_.size()) return Error("the text ends inside a string");
      const char e = text_[at_++];
      switch (e) {
        case '"':
        case '\\':
        case '/':
          out += e;
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'n':
          out += '\n';
          break;
        case 'r':
          out += '\r';
          break;
        case 't':
          out += '\t';
          break;
        case 'u': {
          uint32_t code = 0;
          if (absl::Status status = Hex4(code); !status.ok()) return status;
          if (code >= 0xD800 && code < 0xDC00 && Consume("\\u")) {
            uint32_t low = 0;
            if (absl::Status status = Hex4(low); !status.ok()) return status;
            if (low < 0xDC00 || low >= 0xE000) return Error("an unpaired surrogate in \\u");
            code = 0x10000 + ((code - 0xD800) << 10) + (low - 0xDC00);
          } else if (code >= 0xD800 && code < 0xE000) {
            return Error("an unpaired surrogate in \\u");
          }
          AppendUtf8(code, out);
          break;
        }
        default:
          return Error(absl::StrCat("unknown escape '\\", std::string(1, e), "'"));
      }
    }
  }

  absl::Status Array(JsonValue& out, int depth) {
    out.type_ = JsonValue::Type::kArray;
    ++at_;
    SkipSpace();
    if (Consume("]")) return absl::OkStatus();
    while (true) {
      out.items_.emplace_back();
      if (absl::Status status = Value(out.items_.back(), depth + 1); !status.ok()) return status;
      SkipSpace();
      if (Consume("]")) return absl::OkStatus();
      if (!Consume(",")) return Error("expected ',' or ']' in an array");
    }
  }

  absl::Status Object(JsonValue& out, int depth) {
    out.type_ = JsonValue::Type::kObject;
    ++at_;
    SkipSpace();
    if (Consume("}")) return absl::OkStatus();
    while (true) {
      SkipSpace();
      if (at_ >= text_.size() || text_[at_] != '"') return Error("expected a quoted member name");
      std::string key;
      if (absl::Status status = String(key); !status.ok()) return status;
      SkipSpace();
      if (!Consume(":")) return Error(absl::StrCat("expected ':' after \"", key, "\""));
      out.members_.emplace_back(std::move(key), JsonValue());
      if (absl::Status status = Value(out.members_.back().second, depth + 1); !status.ok())
        return status;
      SkipSpace();
      if (Consume("}")) return absl::OkStatus();
      if (!Consume(",")) return Error("expected ',' or '}' in an object");
    }
  }

  absl::string_view text_;
  absl::string_view origin_;
  size_t at_ = 0;
  int line_ = 1;
};

absl::StatusOr<JsonValue> ParseJson(absl::string_view text, absl::string_view origin) {
  return JsonParser(text, origin).Parse();
}

}  // namespace mocap::io
