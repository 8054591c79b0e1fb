#include "core/io/json_string.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocap::io {
namespace {

// Expected literals are RFC 8259 §7 applied by hand to each input.
TEST(JsonString, QuotesPlainTextUnchanged) {
  EXPECT_EQ(JsonString("walk 02_01"), "\"walk 02_01\"");
  EXPECT_EQ(JsonString(""), "\"\"");
}

TEST(JsonString, EscapesQuoteBackslashAndTheShortControlForms) {
  EXPECT_EQ(JsonString("a\"b\\c\nd\re\tf"), R"("a\"b\\c\nd\re\tf")");
}

TEST(JsonString, EscapesOtherControlCharactersAsUnicode) {
  // U+0001 and U+001F are the ends of the range with no short form.
  EXPECT_EQ(JsonString(std::string("\x01z\x1f", 3)), R"("\u0001z\u001f")");
  EXPECT_EQ(JsonString(std::string("a\0b", 3)), R"("a\u0000b")");
}

TEST(JsonString, PassesUtf8AndDeleteThrough) {
  // "µs" is C2 B5 73 in UTF-8; 0x7f is not a JSON control character.
  EXPECT_EQ(JsonString("\xc2\xb5s\x7f"), "\"\xc2\xb5s\x7f\"");
}

TEST(JsonString, AppendsAfterWhatIsThere) {
  std::string line = "{\"k\": ";
  AppendJsonString("v", line);
  EXPECT_EQ(line, "{\"k\": \"v\"");
}

}  // namespace
}  // namespace mocap::io
