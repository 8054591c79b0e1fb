#include "server/json_logger.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocap::server {
namespace {

using ::testing::MatchesRegex;

TEST(JsonLogger, FormatsFieldsInOrderWithTypes) {
  // Expected text written out by hand from RFC 8259's grammar.
  const std::string line =
      JsonLogger::Format("2024-05-01T12:00:00.000000Z", "info", "session_opened", "ab-3",
                         {{"method", "tkf"}, {"lag_ms", 0}, {"rate_hz", 30.5}, {"tls", true}});
  EXPECT_EQ(line,
            "{\"time\":\"2024-05-01T12:00:00.000000Z\",\"level\":\"info\","
            "\"event\":\"session_opened\",\"session\":\"ab-3\",\"method\":\"tkf\","
            "\"lag_ms\":0,\"rate_hz\":30.5,\"tls\":true}");
}

TEST(JsonLogger, OmitsAnEmptySessionAndWritesNonFiniteAsNull) {
  const std::string line =
      JsonLogger::Format("t", "error", "x", "", {{"v", std::numeric_limits<double>::quiet_NaN()}});
  EXPECT_EQ(line, "{\"time\":\"t\",\"level\":\"error\",\"event\":\"x\",\"v\":null}");
}

TEST(JsonLogger, EscapesQuotesBackslashesAndControlCharacters) {
  // The escaping is io::AppendJsonString's (RFC 8259 §7, tested in
  // json_string_test); here: field values go through it.
  const std::string line = JsonLogger::Format("t", "info", "x", "", {{"m", "a\"b\\c\nd\te\x01"}});
  EXPECT_EQ(
      line,
      "{\"time\":\"t\",\"level\":\"info\",\"event\":\"x\",\"m\":\"a\\\"b\\\\c\\nd\\te\\u0001\"}");
}

TEST(JsonLogger, WritesOneLinePerEventWithAUtcTimestamp) {
  std::vector<std::string> lines;
  JsonLogger logger([&lines](const std::string& line) { lines.push_back(line); });
  logger.Info("a", "s-1", {{"n", 1}});
  logger.Warning("b", "");
  logger.Error("c", "", {{"message", "multi\nline"}});
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_THAT(lines[0], MatchesRegex(R"(\{"time":"[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9:.]{15}Z",)"
                                     R"("level":"info","event":"a","session":"s-1","n":1\})"));
  EXPECT_THAT(lines[1], ::testing::HasSubstr("\"level\":\"warning\""));
  EXPECT_EQ(lines[2].find('\n'), std::string::npos);  // the newline inside is escaped
}

}  // namespace
}  // namespace mocap::server
