#include "core/pipeline/method_spec.h"

#include <string>
#include <vector>

#include "core/pipeline/refiner.h"
#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::pipeline {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// FindMethodSpec indexes the table by the enum's value.
TEST(MethodSpec, RowsAreInTheOrderOfMethod) {
  const std::vector<MethodSpec>& specs = MethodSpecs();
  ASSERT_EQ(specs.size(), 11u);  // Method::kRaw .. Method::kKalmanProjection
  for (size_t i = 0; i < specs.size(); ++i) {
    EXPECT_EQ(static_cast<size_t>(specs[i].method), i) << specs[i].name;
    EXPECT_EQ(FindMethodSpec(specs[i].method), &specs[i]);
  }
  EXPECT_EQ(FindMethodSpec(static_cast<Method>(11)), nullptr);
  EXPECT_EQ(FindMethodSpec(static_cast<Method>(-1)), nullptr);
}

// The names of refiner.h and docs/methods.md, in that order.
TEST(MethodSpec, NamesComeFromTheTable) {
  EXPECT_THAT(MethodNames(),
              ElementsAre("raw", "kf", "ekf", "ukf", "tkf", "tkf+de_raw", "tkf+de_tkf",
                          "tkf+de_ref", "tkf_u-de_tkf", "tkf_u-de_ref", "tkf_g-de_tkf",
                          "tkf_g-de_ref", "default", "one_euro", "kf+projection"));
  // docs/methods.md: default_ref, default_raw, kf+projection_ref, _raw exist too.
  absl::StatusOr<MethodChoice> choice = ParseMethodName("kf+projection_raw");
  ASSERT_THAT(choice.status(), IsOk());
  EXPECT_EQ(choice->method, Method::kKalmanProjection);
  EXPECT_EQ(choice->bone_lengths, BoneLengthSource::kFromRaw);
  EXPECT_EQ(MethodName(*choice), "kf+projection_raw");
  choice = ParseMethodName("default_tkf");
  ASSERT_THAT(choice.status(), IsOk());
  EXPECT_EQ(MethodName(*choice), "default");
  // A method without a bone stage carries no suffix, whatever the source.
  EXPECT_EQ(MethodName({Method::kTobit, BoneLengthSource::kGiven}), "tkf");
  // The DE rows list their sources; nothing else is a name.
  EXPECT_THAT(ParseMethodName("tkf_u-de_raw"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("unknown method")));
  EXPECT_THAT(ParseMethodName("kf_ref"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("kf")));
  EXPECT_EQ(MethodName({static_cast<Method>(42), BoneLengthSource::kFromFilter}), "unknown");
}

// The server's rule (server/session.h): only DE costs milliseconds per
// frame; lag_ms > 0 for the filter-bank methods that run no DE (the fixed-lag
// RTS of docs/methods.md needs a filter to smooth and has no DE stage).
TEST(MethodSpec, CostAndLagByStage) {
  for (const MethodSpec& spec : MethodSpecs()) {
    SCOPED_TRACE(spec.name);
    EXPECT_EQ(spec.cost == CostClass::kOptimiser, spec.runs_de());
    EXPECT_EQ(spec.supports_lag, spec.uses_filter_bank() && !spec.runs_de());
    EXPECT_EQ(SupportsLag(spec.method), spec.supports_lag);
    EXPECT_EQ(spec.uses_bone_lengths(), spec.runs_de() || spec.projects());
  }
  EXPECT_FALSE(SupportsLag(static_cast<Method>(42)));
}

// options() is what the caller passed; the filter the bank runs is the
// method's (MethodSpec::filter), `default`'s the options' default_filter.
TEST(MethodSpec, RefinerKeepsTheOptionsAndRunsTheSpecsFilter) {
  const skeleton::Skeleton skeleton = *skeleton::BuiltIn("cmu21");
  struct Case {
    const char* name;
    filters::FilterMethod runs;
  };
  for (const Case& c :
       {Case{"raw", filters::FilterMethod::kTobit}, Case{"kf", filters::FilterMethod::kKalman},
        Case{"ekf", filters::FilterMethod::kExtended},
        Case{"ukf", filters::FilterMethod::kUnscented}, Case{"tkf", filters::FilterMethod::kTobit},
        Case{"tkf_g-de_tkf", filters::FilterMethod::kTobit},
        Case{"kf+projection", filters::FilterMethod::kKalman},
        Case{"default", filters::FilterMethod::kKalman}}) {
    SCOPED_TRACE(c.name);
    Options options = DefaultOptions(*ParseMethodName(c.name));
    options.filter.method = filters::FilterMethod::kUnscented;  // overridden by the method
    options.nominal_rate_hz = 60.0;
    absl::StatusOr<Refiner> refiner = Refiner::Create(skeleton, options);
    ASSERT_THAT(refiner.status(), IsOk());
    EXPECT_EQ(refiner->options().filter.method, filters::FilterMethod::kUnscented);
    EXPECT_EQ(refiner->options().filter.model.nominal_rate_hz,
              options.filter.model.nominal_rate_hz);
    EXPECT_EQ(refiner->filter_options().method, c.runs);
    EXPECT_EQ(refiner->filter_options().model.nominal_rate_hz, 60.0);
  }
  Options chosen = DefaultOptions(*ParseMethodName("default"));
  chosen.default_filter = filters::FilterMethod::kTobit;
  EXPECT_EQ(Refiner::Create(skeleton, chosen)->filter_options().method,
            filters::FilterMethod::kTobit);
}

// raw and one_euro run no filter bank (Refiner::filter_state is null).
TEST(MethodSpec, FilterStateOnlyWithAFilterBank) {
  const skeleton::Skeleton skeleton = *skeleton::BuiltIn("lower6");
  for (const MethodSpec& spec : MethodSpecs()) {
    SCOPED_TRACE(spec.name);
    Options options = DefaultOptions({spec.method, BoneLengthSource::kFromFilter});
    absl::StatusOr<Refiner> refiner = Refiner::Create(skeleton, options);
    ASSERT_THAT(refiner.status(), IsOk());
    EXPECT_EQ(refiner->filter_state() != nullptr,
              spec.method != Method::kRaw && spec.method != Method::kOneEuro);
  }
}

TEST(MethodSpec, ValidateRefusesAMethodOutsideTheTable) {
  Options options;
  options.method = static_cast<Method>(42);
  EXPECT_THAT(options.Validate(*skeleton::BuiltIn("lower6")),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("not a pipeline::Method")));
}

}  // namespace
}  // namespace mocap::pipeline
