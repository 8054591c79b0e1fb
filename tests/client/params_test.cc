// Params (`--params FILE`, what `tune` writes): filter_method by name, the
// codes 0-3 of older files still read, names written back; the keys from the
// Options structs' VisitFields, the older short keys setting the fields they
// always set, and Format's text reading back to the same options.
#include "client/cli/params.h"

#include <algorithm>
#include <functional>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "core/base/field_visitor.h"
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

using ButterworthOptions = filters::ButterworthFilter::Options;

// Every key's value in the options (ParamValue), key → value.
std::map<std::string, double> AllValues(const pipeline::Options& options,
                                        const ButterworthOptions& butterworth) {
  std::map<std::string, double> values;
  for (const std::string& key : Params::Keys()) {
    absl::StatusOr<double> value = ParamValue(key, options, butterworth);
    EXPECT_TRUE(value.ok()) << key << ": " << value.status();
    if (value.ok()) values[key] = *value;
  }
  return values;
}

TEST(Params, EveryShortKeySetsTheFieldItAlwaysSet) {
  // The keys and fields of ApplyParam's hand-written chain before the keys
  // came from VisitFields, each with a value unlike the field's default.
  struct Case {
    const char* key;
    double value;
    std::function<double(const pipeline::Options&, const ButterworthOptions&)> field;
  };
  using O = const pipeline::Options&;
  using B = const ButterworthOptions&;
  const std::vector<Case> kCases = {
      {"process_noise", 123.5, [](O o, B) { return o.filter.model.process_noise; }},
      {"smoothing_process_noise", 7.25, [](O o, B) { return o.smoothing_process_noise; }},
      {"process_noise_rate_hz", 60, [](O o, B) { return o.process_noise_rate_hz; }},
      {"adaptive_measurement_noise", 1,
       [](O o, B) { return o.filter.adaptive_noise.measurement ? 1.0 : 0.0; }},
      {"adaptive_noise_window_s", 3.5, [](O o, B) { return o.filter.adaptive_noise.window_s; }},
      {"adaptive_noise_min_sigma_m", 0.002,
       [](O o, B) { return o.filter.adaptive_noise.min_sigma_m; }},
      {"adaptive_noise_start_sigma_m", 0.03,
       [](O o, B) { return o.filter.adaptive_noise.start_sigma_m; }},
      {"adaptive_noise_prior_samples", 9,
       [](O o, B) { return o.filter.adaptive_noise.prior_samples; }},
      {"adaptive_noise_max_sigma_m", 0.25,
       [](O o, B) { return o.filter.adaptive_noise.max_sigma_m; }},
      {"smoothing_adaptive_noise", 1,
       [](O o, B) { return o.smoothing_adaptive_noise ? 1.0 : 0.0; }},
      {"velocity_window_frames", 17, [](O o, B) { return o.filter.velocity_window_frames * 1.0; }},
      {"band_margin_sigmas", 1.75, [](O o, B) { return o.filter.band_margin_sigmas; }},
      {"bone_window_frames", 23, [](O o, B) { return o.bone_estimator.window_frames * 1.0; }},
      {"population_size", 31, [](O o, B) { return o.evolution.population_size * 1.0; }},
      {"max_generations", 41, [](O o, B) { return o.evolution.max_generations * 1.0; }},
      {"stall_generations", 7, [](O o, B) { return o.evolution.stall_generations * 1.0; }},
      {"stall_tolerance", 0.001, [](O o, B) { return o.evolution.stall_tolerance; }},
      {"de_data_weight_m", 0.02, [](O o, B) { return o.objective.data_weight_m; }},
      {"scale_factor", 0.7, [](O o, B) { return o.evolution.scale_factor; }},
      {"crossover_rate", 0.3, [](O o, B) { return o.evolution.crossover_rate; }},
      {"min_cutoff_hz", 0.8, [](O o, B) { return o.one_euro.min_cutoff_hz; }},
      {"beta", 0.4, [](O o, B) { return o.one_euro.beta; }},
      {"derivative_cutoff_hz", 2.5, [](O o, B) { return o.one_euro.derivative_cutoff_hz; }},
      {"projection_feedback", 0, [](O o, B) { return o.projection_feedback ? 1.0 : 0.0; }},
      {"bone_prior_weight", 4, [](O o, B) { return o.bone_estimator.prior_weight; }},
      {"bone_symmetry_weight", 6, [](O o, B) { return o.bone_estimator.symmetry_weight; }},
      {"bone_prior_sigma_m", 0.05, [](O o, B) { return o.bone_estimator.prior_sample_sigma_m; }},
      {"bone_range_guard_floor", 0.2, [](O o, B) { return o.bone_estimator.range_guard_floor; }},
      {"bone_range_guard", 0, [](O o, B) { return o.bone_estimator.range_guard ? 1.0 : 0.0; }},
      {"missing_velocity_decay_s", 0.5, [](O o, B) { return o.filter.missing_velocity_decay_s; }},
      {"bone_gate_m", 0.08, [](O o, B) { return o.bone_estimator.gate_m; }},
      {"bone_debias_fraction", 0.6, [](O o, B) { return o.bone_debias_fraction; }},
      {"debias_bone_lengths", 1, [](O o, B) { return o.debias_bone_lengths ? 1.0 : 0.0; }},
      {"projection_tolerance_m", 1e-5, [](O o, B) { return o.projection.tolerance_m; }},
      {"projection_fast_iterations", 3, [](O o, B) { return o.projection.fast_iterations * 1.0; }},
      {"projection_accept_violation_m", 0.004,
       [](O o, B) { return o.projection.accept_violation_m; }},
      {"filter_method", 2, [](O o, B) { return static_cast<double>(o.default_filter); }},
      {"cutoff_hz", 4.5, [](O, B b) { return b.cutoff_hz; }},
  };
  const pipeline::Options kDefaults;
  const ButterworthOptions kButterworthDefaults;
  const std::map<std::string, double> before = AllValues(kDefaults, kButterworthDefaults);
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.key);
    ASSERT_NE(c.field(kDefaults, kButterworthDefaults), c.value) << "not a distinctive value";
    pipeline::Options options;
    ButterworthOptions butterworth;
    ASSERT_TRUE(ApplyParam(c.key, c.value, options, &butterworth).ok());
    EXPECT_EQ(c.field(options, butterworth), c.value);
    // No other field moved: every key of another path reads its default.
    const std::string path = Params::FieldOf(c.key)->path;
    for (const auto& [key, value] : AllValues(options, butterworth)) {
      if (Params::FieldOf(key)->path != path) {
        EXPECT_EQ(value, before.at(key)) << key;
      }
    }
  }
  // measurement_sigma_m takes a σ and stores the variances (the conversion).
  pipeline::Options options;
  ASSERT_TRUE(ApplyParam("measurement_sigma_m", 0.031, options, nullptr).ok());
  EXPECT_EQ(options.filter.measurement_noise.variances_m2,
            filters::MeasurementNoise::FromSigma(0.031).variances_m2);
  // Without Butterworth options (the streaming methods), cutoff_hz is ignored, as it always was.
  EXPECT_TRUE(ApplyParam("cutoff_hz", 4.5, options, nullptr).ok());
}

TEST(Params, AFieldWithoutAShortKeyIsSetByItsPath) {
  absl::StatusOr<Params> params = Params::Parse(
      "default.filter.tobit.max_abs_z = 7.5\n"
      "default.filter.unscented.alpha = 0.5\n"
      "default.bone_estimator.after_calibration = running_mean\n"
      "default.seed = 42\n"
      "default.filter.model.process_noise = 90\n"  // a short key's field by its path too
      "butterworth.butterworth.pad_samples = 5\n",
      "paths.params");
  ASSERT_TRUE(params.ok()) << params.status();
  absl::StatusOr<pipeline::Options> options = params->StreamingOptions("default");
  ASSERT_TRUE(options.ok()) << options.status();
  EXPECT_EQ(options->filter.tobit.max_abs_z, 7.5);
  EXPECT_EQ(options->filter.unscented.alpha, 0.5);
  EXPECT_EQ(options->bone_estimator.after_calibration,
            optimise::BoneLengthEstimator::AfterCalibration::kRunningMean);
  EXPECT_EQ(options->seed, 42u);
  EXPECT_EQ(options->filter.model.process_noise, 90.0);
  absl::StatusOr<pipeline::OfflineOptions> offline = params->OfflineOptions("butterworth");
  ASSERT_TRUE(offline.ok()) << offline.status();
  EXPECT_EQ(offline->butterworth.pad_samples, 5);
}

TEST(Params, AnUnknownKeyIsRefusedByName) {
  const auto message = [](const std::string& text) {
    absl::StatusOr<Params> params = Params::Parse(text, "bad.params");
    EXPECT_FALSE(params.ok()) << text;
    EXPECT_EQ(params.status().code(), absl::StatusCode::kInvalidArgument);
    return std::string(params.status().message());
  };
  EXPECT_EQ(message("default.no_such_key = 1"), "bad.params:1: unknown parameter 'no_such_key'");
  EXPECT_EQ(message("\ndefault.filter.model.no_such = 1"),
            "bad.params:2: unknown parameter 'filter.model.no_such'");
  // A nested struct is not a value, and what the command or the method decides is not a key.
  EXPECT_EQ(message("default.filter = 1"), "bad.params:1: unknown parameter 'filter'");
  EXPECT_EQ(message("default.lag_ms = 100"), "bad.params:1: unknown parameter 'lag_ms'");
  EXPECT_EQ(message("default.method = 1"), "bad.params:1: unknown parameter 'method'");
  EXPECT_EQ(message("default.filter.method = kf"),
            "bad.params:1: unknown parameter 'filter.method'");
  // Two names of one field on one method.
  EXPECT_EQ(message("default.process_noise = 1\ndefault.filter.model.process_noise = 2"),
            "bad.params:2: default.filter.model.process_noise sets filter.model.process_noise "
            "as default.process_noise does");
  pipeline::Options options;
  EXPECT_EQ(ApplyParam("no_such_key", 1, options, nullptr).message(),
            "unknown parameter 'no_such_key'");
  EXPECT_EQ(ApplyParam("bone_estimator.after_calibration", 3, options, nullptr).message(),
            "bone_estimator.after_calibration must be freeze, track_median or running_mean "
            "(or 0..2)");
}

TEST(Params, FormatThenParseGivesTheSameOptions) {
  // Every field once (the first key of each path), each at a value unlike its
  // default, the reals at sevenths (no short decimal: Format must write every digit).
  const pipeline::OfflineOptions kOfflineDefaults = *Params().OfflineOptions("offline");
  const pipeline::Options& kDefaults = kOfflineDefaults.streaming;
  const ButterworthOptions& kButterworthDefaults = kOfflineDefaults.butterworth;
  Params params;
  std::set<std::string> paths;
  int i = 0;
  for (const std::string& key : Params::Keys()) {
    const std::optional<Params::Field> field = Params::FieldOf(key);
    ASSERT_TRUE(field.has_value()) << key;
    if (!paths.insert(field->path).second) continue;
    const double old_value = *ParamValue(key, kDefaults, kButterworthDefaults);
    double value = (++i) / 7.0;
    switch (field->type) {
      case Params::Field::Type::kInteger:
        value = old_value + i;
        break;
      case Params::Field::Type::kBool:
        value = 1.0 - old_value;
        break;
      case Params::Field::Type::kChoice:
        value = std::fmod(old_value + 1, static_cast<double>(field->choices.size()));
        break;
      case Params::Field::Type::kReal:
        break;
    }
    params.Set("offline", key, value);
  }
  absl::StatusOr<pipeline::OfflineOptions> written = params.OfflineOptions("offline");
  ASSERT_TRUE(written.ok()) << written.status();

  const std::string text = params.Format();
  // Enums by name.
  for (const auto& [key, value] : params.Of("offline")) {
    const Params::Field field = *Params::FieldOf(key);
    if (field.type != Params::Field::Type::kChoice) continue;
    const std::string line =
        "offline." + key + " = " + field.choices.at(static_cast<size_t>(value)) + "\n";
    EXPECT_NE(text.find(line), std::string::npos) << line << text;
  }
  absl::StatusOr<Params> read = Params::Parse(text, "written.params");
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->Of("offline"), params.Of("offline"));
  absl::StatusOr<pipeline::OfflineOptions> again = read->OfflineOptions("offline");
  ASSERT_TRUE(again.ok()) << again.status();

  const std::map<std::string, double> defaults = AllValues(kDefaults, kButterworthDefaults);
  const std::map<std::string, double> before = AllValues(written->streaming, written->butterworth);
  const std::map<std::string, double> after = AllValues(again->streaming, again->butterworth);
  for (const auto& [key, value] : before) {
    EXPECT_NE(value, defaults.at(key)) << key << " was not applied";
    EXPECT_EQ(after.at(key), value) << key;
  }
  EXPECT_EQ(again->streaming.filter.measurement_noise.variances_m2,
            written->streaming.filter.measurement_noise.variances_m2);
}

// Dotted paths of every number, bool and enum field, recursing into nested
// Options structs: an independent walk of the VisitFields lists.
class PathCollector {
 public:
  explicit PathCollector(std::string prefix, std::vector<std::string>& paths)
      : prefix_(std::move(prefix)), paths_(paths) {}
  template <typename T>
  void operator()(const char* name, T& field, base::FieldRole = base::FieldRole::kBound) {
    const std::string path = prefix_.empty() ? name : prefix_ + "." + name;
    if constexpr (base::HasVisitFields<T>::value) {
      PathCollector inner(path, paths_);
      field.VisitFields(inner);
    } else if constexpr (std::is_arithmetic_v<T> || std::is_enum_v<T>) {
      paths_.push_back(path);
    }
  }

 private:
  std::string prefix_;
  std::vector<std::string>& paths_;
};

TEST(Params, KeysHoldEveryVisitedField) {
  // So a field added to a VisitFields list is a key without an edit to params.cc.
  std::vector<std::string> visited;
  PathCollector collector("", visited);
  pipeline::Options options;
  options.VisitFields(collector);
  ButterworthOptions butterworth;
  collector("butterworth", butterworth);
  // What the line's method, the command or the Refiner decides (params.h).
  const std::set<std::string> kNotKeys = {"method",
                                          "bone_lengths",
                                          "lag_ms",
                                          "nominal_rate_hz",
                                          "filter.method",
                                          "filter.model.nominal_rate_hz",
                                          "one_euro.nominal_rate_hz"};
  const std::vector<std::string>& keys = Params::Keys();
  int checked = 0;
  for (const std::string& path : visited) {
    if (kNotKeys.count(path) > 0) continue;
    ++checked;
    EXPECT_NE(std::find(keys.begin(), keys.end(), path), keys.end()) << path;
    ASSERT_TRUE(Params::FieldOf(path).has_value()) << path;
    EXPECT_EQ(Params::FieldOf(path)->path, path);
  }
  // Counted by hand in the headers' VisitFields lists: 70 number, bool and
  // enum fields in pipeline::Options and its nested structs (16 top-level,
  // filter 22, bone_estimator 10, evolution 8, projection 8, angles 1,
  // one_euro 4, objective 1), 3 in the Butterworth's, less the 7 not-keys.
  EXPECT_EQ(checked, 66);
}

}  // namespace
}  // namespace mocap::cli
