// Params (`--params FILE`, what `tune` writes): filter_method by name, the
// codes 0-3 of older files still read, names written back.
#include "client/cli/params.h"

#include <string>

#include "gtest/gtest.h"

namespace mocap::cli {
namespace {

filters::FilterMethod DefaultFilter(const std::string& text) {
  absl::StatusOr<Params> params = Params::Parse(text, "test.params");
  EXPECT_TRUE(params.ok()) << params.status();
  if (!params.ok()) return filters::FilterMethod::kKalman;
  absl::StatusOr<pipeline::Options> options = params->StreamingOptions("default");
  EXPECT_TRUE(options.ok()) << options.status();
  return options.ok() ? options->default_filter : filters::FilterMethod::kKalman;
}

TEST(Params, FilterMethodTakesTheNamesOfTheMethodsThatRunThatFilter) {
  // The names are those of the single-filter methods (MethodSpec, method_spec.cc).
  const struct {
    const char* name;
    filters::FilterMethod filter;
    pipeline::Method method;
  } kCases[] = {
      {"kf", filters::FilterMethod::kKalman, pipeline::Method::kKalman},
      {"ekf", filters::FilterMethod::kExtended, pipeline::Method::kExtendedKalman},
      {"ukf", filters::FilterMethod::kUnscented, pipeline::Method::kUnscentedKalman},
      {"tkf", filters::FilterMethod::kTobit, pipeline::Method::kTobit},
  };
  for (const auto& c : kCases) {
    SCOPED_TRACE(c.name);
    EXPECT_EQ(DefaultFilter(std::string("default.filter_method = ") + c.name), c.filter);
    ASSERT_TRUE(pipeline::ParseMethodName(c.name).ok());
    EXPECT_EQ(pipeline::ParseMethodName(c.name)->method, c.method);
  }
  // `offline` reads it too.
  absl::StatusOr<Params> params = Params::Parse("offline.filter_method = ukf\n", "test.params");
  ASSERT_TRUE(params.ok()) << params.status();
  absl::StatusOr<pipeline::OfflineOptions> offline = params->OfflineOptions("offline");
  ASSERT_TRUE(offline.ok()) << offline.status();
  EXPECT_EQ(offline->streaming.default_filter, filters::FilterMethod::kUnscented);
}

TEST(Params, FilterMethodStillReadsTheCodesOfOlderFiles) {
  // 0 KF, 1 EKF, 2 UKF, 3 TKF, as files written before the names have them.
  EXPECT_EQ(DefaultFilter("default.filter_method = 0"), filters::FilterMethod::kKalman);
  EXPECT_EQ(DefaultFilter("default.filter_method = 1"), filters::FilterMethod::kExtended);
  EXPECT_EQ(DefaultFilter("default.filter_method = 2"), filters::FilterMethod::kUnscented);
  EXPECT_EQ(DefaultFilter("default.filter_method = 3"), filters::FilterMethod::kTobit);
  // A code outside 0-3 parses as a number and is refused where it is applied.
  absl::StatusOr<Params> params = Params::Parse("default.filter_method = 7", "test.params");
  ASSERT_TRUE(params.ok()) << params.status();
  EXPECT_EQ(params->StreamingOptions("default").status().message(),
            "filter_method must be kf, ekf, ukf or tkf (or 0..3)");
}

TEST(Params, FormatWritesTheFilterMethodByName) {
  absl::StatusOr<Params> params =
      Params::Parse("default.filter_method = 1\ndefault.process_noise = 119\n", "tuned.params");
  ASSERT_TRUE(params.ok()) << params.status();
  const std::string text = params->Format();
  EXPECT_EQ(text, "default.filter_method = ekf\ndefault.process_noise = 119\n");
  absl::StatusOr<Params> again = Params::Parse(text, "again.params");
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->Of("default"), params->Of("default"));
}

TEST(Params, AnUnknownFilterNameNamesTheLineAndTheChoices) {
  absl::StatusOr<Params> params =
      Params::Parse("# tuned\ndefault.filter_method = kalman\n", "bad.params");
  ASSERT_FALSE(params.ok());
  EXPECT_EQ(params.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(params.status().message(),
            "bad.params:2: filter_method must be kf, ekf, ukf or tkf (or 0..3), got 'kalman'");
  // Other keys still take numbers only.
  EXPECT_FALSE(Params::Parse("default.process_noise = kf", "bad.params").ok());
}

}  // namespace
}  // namespace mocap::cli
