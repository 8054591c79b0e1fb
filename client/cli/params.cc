#include "client/cli/params.h"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/base/field_visitor.h"
#include "core/pipeline/sensor_profile.h"

namespace mocap::cli {
namespace {

using ButterworthOptions = filters::ButterworthFilter::Options;

// The short keys of older files, each another name of one field's path. A
// key that is its own path needs no entry (smoothing_process_noise,
// process_noise_rate_hz, smoothing_adaptive_noise, projection_feedback,
// debias_bone_lengths, bone_debias_fraction), and a field without an entry is
// a key by its path alone. measurement_sigma_m, a σ stored as variances, is
// the one key with a conversion (kMeasurementSigmaKey below).
struct ShortKey {
  const char* key;
  const char* path;
};
constexpr ShortKey kKeyTable[] = {
    {"process_noise", "filter.model.process_noise"},
    {"velocity_window_frames", "filter.velocity_window_frames"},
    {"band_margin_sigmas", "filter.band_margin_sigmas"},
    {"missing_velocity_decay_s", "filter.missing_velocity_decay_s"},
    {"adaptive_measurement_noise", "filter.adaptive_noise.measurement"},
    {"adaptive_noise_window_s", "filter.adaptive_noise.window_s"},
    {"adaptive_noise_prior_samples", "filter.adaptive_noise.prior_samples"},
    {"adaptive_noise_start_sigma_m", "filter.adaptive_noise.start_sigma_m"},
    {"adaptive_noise_min_sigma_m", "filter.adaptive_noise.min_sigma_m"},
    {"adaptive_noise_max_sigma_m", "filter.adaptive_noise.max_sigma_m"},
    {"bone_window_frames", "bone_estimator.window_frames"},
    {"bone_gate_m", "bone_estimator.gate_m"},
    {"bone_prior_weight", "bone_estimator.prior_weight"},
    {"bone_symmetry_weight", "bone_estimator.symmetry_weight"},
    {"bone_prior_sigma_m", "bone_estimator.prior_sample_sigma_m"},
    {"bone_range_guard", "bone_estimator.range_guard"},
    {"bone_range_guard_floor", "bone_estimator.range_guard_floor"},
    {"population_size", "evolution.population_size"},
    {"scale_factor", "evolution.scale_factor"},
    {"crossover_rate", "evolution.crossover_rate"},
    {"max_generations", "evolution.max_generations"},
    {"stall_tolerance", "evolution.stall_tolerance"},
    {"stall_generations", "evolution.stall_generations"},
    {"de_data_weight_m", "objective.data_weight_m"},
    {"projection_tolerance_m", "projection.tolerance_m"},
    {"projection_fast_iterations", "projection.fast_iterations"},
    {"projection_accept_violation_m", "projection.accept_violation_m"},
    {"min_cutoff_hz", "one_euro.min_cutoff_hz"},
    {"beta", "one_euro.beta"},
    {"derivative_cutoff_hz", "one_euro.derivative_cutoff_hz"},
    {"filter_method", "default_filter"},
    {"cutoff_hz", "butterworth.cutoff_hz"},
};

// σ per axis (m), the same on every axis: filter.measurement_noise =
// MeasurementNoise::FromSigma(value), read back as its σ.
constexpr char kMeasurementSigmaKey[] = "measurement_sigma_m";
constexpr char kMeasurementNoisePath[] = "filter.measurement_noise";

// Fields that are not keys: the method name of the line decides method and
// bone_lengths (skipped by type in KeyFields), the commands set lag_ms
// (--lag_ms) and nominal_rate_hz (the recording's rate) after the file is
// applied, and the Refiner overwrites the others from the method
// (MethodSpec::filter) and nominal_rate_hz (Refiner::filter_options()).
constexpr const char* kNotKeys[] = {"lag_ms", "nominal_rate_hz", "filter.method",
                                    "filter.model.nominal_rate_hz", "one_euro.nominal_rate_hz"};

// The names of an enum field's values, each at its code (the enumerators are
// 0, 1, ... in order). An enum field of an Options struct without names here
// does not compile (EnumNames<T> is incomplete); an enumerator added to one of
// these enums needs its name added here, or its code is refused.
template <typename E>
struct EnumNames;
// The methods that run that filter alone (MethodSpec, method_spec.cc); the
// codes 0 KF, 1 EKF, 2 UKF, 3 TKF are what older files write.
template <>
struct EnumNames<filters::FilterMethod> {
  static constexpr const char* kNames[] = {"kf", "ekf", "ukf", "tkf"};
};
template <>
struct EnumNames<filters::ProcessNoiseForm> {
  static constexpr const char* kNames[] = {"piecewise_white_acceleration",
                                           "continuous_white_acceleration"};
};
template <>
struct EnumNames<optimise::BoundsHandling> {
  static constexpr const char* kNames[] = {"none", "redraw_uniform", "midpoint_to_parent"};
};
template <>
struct EnumNames<optimise::BoneLengthEstimator::AfterCalibration> {
  static constexpr const char* kNames[] = {"freeze", "track_median", "running_mean"};
};
template <>
struct EnumNames<optimise::BoneProjection::Weighting> {
  static constexpr const char* kNames[] = {"covariance", "equal"};
};
template <>
struct EnumNames<angles::AbductionConvention> {
  static constexpr const char* kNames[] = {"joint_coordinate_system", "frontal_projection"};
};

template <typename E>
std::vector<std::string> ChoicesOf() {
  return {std::begin(EnumNames<E>::kNames), std::end(EnumNames<E>::kNames)};
}

// "kf, ekf, ukf or tkf (or 0..3)"
std::string ChoiceList(const std::vector<std::string>& choices) {
  std::string text;
  for (size_t i = 0; i < choices.size(); ++i) {
    if (i > 0) text += i + 1 == choices.size() ? " or " : ", ";
    text += choices[i];
  }
  return absl::StrCat(text, " (or 0..", choices.size() - 1, ")");
}

// Calls on_field(path, field) for every field of an Options struct that is a
// key, at its dotted path: the numbers, bools and enums, nested structs
// recursed; vectors and kNotKeys skipped.
template <typename OnField>
class KeyFields {
 public:
  KeyFields(std::string prefix, OnField& on_field)
      : prefix_(std::move(prefix)), on_field_(on_field) {}

  template <typename T>
  void operator()(const char* name, T& field, base::FieldRole = base::FieldRole::kBound) {
    if constexpr (std::is_same_v<T, pipeline::Method> ||
                  std::is_same_v<T, pipeline::BoneLengthSource>) {
      return;  // the line's method name
    } else {
      std::string path = prefix_.empty() ? std::string(name) : absl::StrCat(prefix_, ".", name);
      for (const char* not_key : kNotKeys) {
        if (path == not_key) return;
      }
      if constexpr (base::HasVisitFields<T>::value) {
        KeyFields inner(std::move(path), on_field_);
        field.VisitFields(inner);
      } else if constexpr (std::is_enum_v<T> || std::is_arithmetic_v<T>) {
        static_assert(std::is_enum_v<T> || std::is_same_v<T, double> || std::is_same_v<T, int> ||
                          std::is_same_v<T, bool> || std::is_same_v<T, uint64_t>,
                      "a number type --params does not convert (SetField, FieldValue)");
        on_field_(path, field);
      }
      // Otherwise a vector (std::vector, Eigen): not a key.
    }
  }

 private:
  std::string prefix_;
  OnField& on_field_;
};

// Every key field of options and butterworth (under "butterworth.").
template <typename OnField>
void VisitKeyFields(pipeline::Options& options, ButterworthOptions& butterworth, OnField on_field) {
  KeyFields<OnField> visitor("", on_field);
  options.VisitFields(visitor);
  visitor("butterworth", butterworth);
}

template <typename T>
Params::Field::Type TypeOf() {
  if constexpr (std::is_enum_v<T>) return Params::Field::Type::kChoice;
  if constexpr (std::is_same_v<T, bool>) return Params::Field::Type::kBool;
  if constexpr (std::is_same_v<T, double>) return Params::Field::Type::kReal;
  return Params::Field::Type::kInteger;
}

template <typename T>
absl::Status SetField(const std::string& key, double value, T& field) {
  if constexpr (std::is_enum_v<T>) {
    const long code = std::lround(value);
    if (!(std::abs(value) < 1e9) || code < 0 ||
        code >= static_cast<long>(std::size(EnumNames<T>::kNames))) {
      return absl::InvalidArgumentError(absl::StrCat(key, " must be ", ChoiceList(ChoicesOf<T>())));
    }
    field = static_cast<T>(code);
  } else if constexpr (std::is_same_v<T, bool>) {
    field = value != 0.0;
  } else if constexpr (std::is_same_v<T, int>) {
    if (!(std::abs(value) <= std::numeric_limits<int>::max())) {
      return absl::InvalidArgumentError(absl::StrCat(key, " must be an int, got ", value));
    }
    field = static_cast<int>(std::lround(value));
  } else if constexpr (std::is_same_v<T, uint64_t>) {
    // Doubles hold every integer up to 2⁵³ exactly.
    if (!(value >= 0.0 && value <= 9007199254740992.0)) {
      return absl::InvalidArgumentError(
          absl::StrCat(key, " must be an integer in [0, 2^53], got ", value));
    }
    field = static_cast<uint64_t>(std::llround(value));
  } else {
    field = value;
  }
  return absl::OkStatus();
}

template <typename T>
double FieldValue(const T& field) {
  if constexpr (std::is_same_v<T, bool>) return field ? 1.0 : 0.0;
  return static_cast<double>(field);
}

// The path a key sets: its kKeyTable entry's, measurement_sigma_m's, or the
// key itself.
std::string PathOf(const std::string& key) {
  for (const ShortKey& entry : kKeyTable) {
    if (key == entry.key) return entry.path;
  }
  if (key == kMeasurementSigmaKey) return kMeasurementNoisePath;
  return key;
}

// Keys(): the short keys, measurement_sigma_m, every key field's path.
std::vector<std::string> ListKeys() {
  std::vector<std::string> keys;
  for (const ShortKey& entry : kKeyTable) keys.push_back(entry.key);
  keys.push_back(kMeasurementSigmaKey);
  pipeline::Options options;
  ButterworthOptions butterworth;
  VisitKeyFields(options, butterworth,
                 [&](const std::string& path, auto&) { keys.push_back(path); });
  return keys;
}

// The code of an enum value as a line writes it: a name's index, or the code
// itself as older files write filter_method (ApplyParam checks its range).
std::optional<double> ChoiceValue(const std::vector<std::string>& choices, absl::string_view text) {
  for (size_t i = 0; i < choices.size(); ++i) {
    if (text == choices[i]) return static_cast<double>(i);
  }
  double code = 0.0;
  if (absl::SimpleAtod(text, &code) && std::isfinite(code)) return code;
  return std::nullopt;
}

// The number in the fewest significant digits (at least 6, as files have
// always been written) that reads back to the same double.
std::string ShortestNumber(double value) {
  for (int digits = 6; digits < 17; ++digits) {
    const std::string text = absl::StrFormat("%.*g", digits, value);
    double back = 0.0;
    if (absl::SimpleAtod(text, &back) && back == value) return text;
  }
  return absl::StrFormat("%.17g", value);
}

}  // namespace

const std::vector<std::string>& Params::Keys() {
  static const auto* const kKeys = new std::vector<std::string>(ListKeys());
  return *kKeys;
}

std::optional<Params::Field> Params::FieldOf(const std::string& key) {
  const std::string path = PathOf(key);
  if (path == kMeasurementNoisePath) return Field{path, Field::Type::kReal, {}};
  std::optional<Field> found;
  pipeline::Options options;
  ButterworthOptions butterworth;
  VisitKeyFields(options, butterworth, [&](const std::string& field_path, auto& field) {
    using T = std::decay_t<decltype(field)>;
    if (field_path != path) return;
    found = Field{path, TypeOf<T>(), {}};
    if constexpr (std::is_enum_v<T>) found->choices = ChoicesOf<T>();
  });
  return found;
}

absl::Status ApplyParam(const std::string& key, double value, pipeline::Options& options,
                        ButterworthOptions* butterworth) {
  const std::string path = PathOf(key);
  if (path == kMeasurementNoisePath) {
    options.filter.measurement_noise = filters::MeasurementNoise::FromSigma(value);
    return absl::OkStatus();
  }
  ButterworthOptions ignored;
  ButterworthOptions& target = butterworth != nullptr ? *butterworth : ignored;
  std::optional<absl::Status> applied;
  VisitKeyFields(options, target, [&](const std::string& field_path, auto& field) {
    if (field_path == path) applied = SetField(key, value, field);
  });
  if (!applied) return absl::InvalidArgumentError(absl::StrCat("unknown parameter '", key, "'"));
  return *applied;
}

absl::StatusOr<double> ParamValue(const std::string& key, const pipeline::Options& options,
                                  const ButterworthOptions& butterworth) {
  const std::string path = PathOf(key);
  if (path == kMeasurementNoisePath) {
    const Eigen::Vector3d sigmas_m = options.filter.measurement_noise.sigmas_m();
    if (!(sigmas_m.x() == sigmas_m.y() && sigmas_m.y() == sigmas_m.z())) {
      return absl::InvalidArgumentError(
          absl::StrCat(key, ": the measurement noise differs between axes"));
    }
    return sigmas_m.x();
  }
  pipeline::Options options_copy = options;  // VisitFields is not const
  ButterworthOptions butterworth_copy = butterworth;
  std::optional<double> value;
  VisitKeyFields(options_copy, butterworth_copy, [&](const std::string& field_path, auto& field) {
    if (field_path == path) value = FieldValue(field);
  });
  if (!value) return absl::InvalidArgumentError(absl::StrCat("unknown parameter '", key, "'"));
  return *value;
}

absl::StatusOr<Params> Params::Parse(const std::string& text, const std::string& origin) {
  Params params;
  std::map<std::string, std::map<std::string, std::string>> paths;  // method → path → key
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    if (const size_t hash = line.find('#'); hash != absl::string_view::npos)
      line = line.substr(0, hash);
    line = absl::StripAsciiWhitespace(line);
    if (line.empty()) continue;
    const std::vector<absl::string_view> sides = absl::StrSplit(line, '=');
    const auto where = [&] { return absl::StrCat(origin, ":", line_number, ": "); };
    if (sides.size() != 2) {
      return absl::InvalidArgumentError(absl::StrCat(where(), "expected 'method.key = value'"));
    }
    const absl::string_view name = absl::StripAsciiWhitespace(sides[0]);
    // The method is up to the first '.', the key (a path may have dots) after it.
    const size_t dot = name.find('.');
    if (dot == absl::string_view::npos || dot == 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(where(), "expected 'method.key', got '", name, "'"));
    }
    const std::string method(name.substr(0, dot));
    const std::string key(name.substr(dot + 1));
    const std::optional<Field> field = FieldOf(key);
    if (!field)
      return absl::InvalidArgumentError(absl::StrCat(where(), "unknown parameter '", key, "'"));
    // Two names of one field on one method: which wins would be the keys'
    // order. (One key twice: the last line wins, as it always has.)
    const auto [other, inserted] = paths[method].emplace(field->path, key);
    if (!inserted && other->second != key) {
      return absl::InvalidArgumentError(absl::StrCat(where(), method, ".", key, " sets ",
                                                     field->path, " as ", method, ".",
                                                     other->second, " does"));
    }
    const absl::string_view text = absl::StripAsciiWhitespace(sides[1]);
    if (field->type == Field::Type::kChoice) {
      const std::optional<double> code = ChoiceValue(field->choices, text);
      if (!code) {
        return absl::InvalidArgumentError(absl::StrCat(
            where(), key, " must be ", ChoiceList(field->choices), ", got '", text, "'"));
      }
      params.Set(method, key, *code);
      continue;
    }
    double value = 0.0;
    if (!absl::SimpleAtod(text, &value) || !std::isfinite(value)) {
      return absl::InvalidArgumentError(
          absl::StrCat(where(), "value of ", name, " is not a number: '", sides[1], "'"));
    }
    params.Set(method, key, value);
  }
  return params;
}

absl::StatusOr<Params> Params::ReadFile(const std::string& path) {
  std::ifstream file(path);
  if (!file) return absl::NotFoundError(absl::StrCat("cannot open parameter file ", path));
  std::stringstream text;
  text << file.rdbuf();
  return Parse(text.str(), path);
}

void Params::Set(const std::string& method, const std::string& key, double value) {
  values_[method][key] = value;
}

std::map<std::string, double> Params::Of(const std::string& method) const {
  auto found = values_.find(method);
  return found == values_.end() ? std::map<std::string, double>{} : found->second;
}

std::string Params::Format() const {
  std::string text;
  for (const auto& [method, entries] : values_) {
    for (const auto& [key, value] : entries) {
      const std::optional<Field> field = FieldOf(key);
      const std::string* name = nullptr;
      if (field && field->type == Field::Type::kChoice && value >= 0 &&
          value < static_cast<double>(field->choices.size()) && value == std::floor(value)) {
        name = &field->choices[static_cast<size_t>(value)];
      }
      absl::StrAppend(&text, method, ".", key, " = ",
                      name != nullptr ? *name : ShortestNumber(value), "\n");
    }
  }
  return text;
}

absl::StatusOr<pipeline::Options> Params::StreamingOptions(const std::string& method,
                                                           const std::string& sensor) const {
  absl::StatusOr<pipeline::MethodChoice> choice = pipeline::ParseMethodName(method);
  if (!choice.ok()) return choice.status();
  pipeline::Options options = pipeline::DefaultOptions(*choice);
  if (!sensor.empty()) {
    if (absl::Status applied = pipeline::ApplySensorProfile(sensor, options); !applied.ok()) {
      return applied;
    }
  }
  for (const auto& [key, value] : Of(method)) {
    if (absl::Status applied = ApplyParam(key, value, options, nullptr); !applied.ok())
      return applied;
  }
  return options;
}

absl::StatusOr<pipeline::OfflineOptions> Params::OfflineOptions(const std::string& method,
                                                                const std::string& sensor) const {
  absl::StatusOr<pipeline::OfflineMethod> offline = pipeline::ParseOfflineMethodName(method);
  if (!offline.ok()) return offline.status();
  pipeline::OfflineOptions options = pipeline::DefaultOfflineOptions(*offline);
  if (!sensor.empty()) {
    if (absl::Status applied = pipeline::ApplySensorProfile(sensor, options); !applied.ok()) {
      return applied;
    }
  }
  for (const auto& [key, value] : Of(method)) {
    if (absl::Status applied = ApplyParam(key, value, options.streaming, &options.butterworth);
        !applied.ok()) {
      return applied;
    }
  }
  return options;
}

}  // namespace mocap::cli
