#include "client/cli/params.h"

#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/pipeline/sensor_profile.h"

namespace mocap::cli {
namespace {

// filter_method: the filter of `default` and `offline`, named as the method
// that runs that filter alone (its MethodSpec row, method_spec.cc); its index is the code of
// older files (0 KF, 1 EKF, 2 UKF, 3 TKF), the filters::FilterMethod value.
struct NamedFilter {
  const char* name;
  filters::FilterMethod filter;
};
constexpr NamedFilter kFilterMethods[] = {{"kf", filters::FilterMethod::kKalman},
                                          {"ekf", filters::FilterMethod::kExtended},
                                          {"ukf", filters::FilterMethod::kUnscented},
                                          {"tkf", filters::FilterMethod::kTobit}};

// The filter_method value of a line: a name's code, or the code itself as
// older files write it (ApplyParam checks its range, as it always did).
std::optional<double> FilterMethodValue(absl::string_view text) {
  for (const NamedFilter& named : kFilterMethods) {
    if (text == named.name) return static_cast<double>(named.filter);
  }
  double code = 0.0;
  if (absl::SimpleAtod(text, &code) && std::isfinite(code)) return code;
  return std::nullopt;
}

// The name of a filter_method value that is exactly a code; nullptr otherwise.
const char* FilterMethodName(double value) {
  for (const NamedFilter& named : kFilterMethods) {
    if (value == static_cast<double>(named.filter)) return named.name;
  }
  return nullptr;
}

}  // namespace

const std::vector<std::string>& Params::Keys() {
  static const auto* const kKeys = new std::vector<std::string>{"process_noise",
                                                                "measurement_sigma_m",
                                                                "velocity_window_frames",
                                                                "band_margin_sigmas",
                                                                "bone_window_frames",
                                                                "population_size",
                                                                "max_generations",
                                                                "stall_generations",
                                                                "stall_tolerance",
                                                                "de_data_weight_m",
                                                                "scale_factor",
                                                                "crossover_rate",
                                                                "min_cutoff_hz",
                                                                "beta",
                                                                "derivative_cutoff_hz",
                                                                "cutoff_hz",
                                                                "projection_feedback",
                                                                "debias_bone_lengths",
                                                                "filter_method",
                                                                "projection_tolerance_m",
                                                                "projection_fast_iterations",
                                                                "projection_accept_violation_m",
                                                                "bone_debias_fraction",
                                                                "bone_prior_weight",
                                                                "bone_symmetry_weight",
                                                                "bone_prior_sigma_m",
                                                                "bone_gate_m",
                                                                "missing_velocity_decay_s",
                                                                "bone_range_guard",
                                                                "bone_range_guard_floor",
                                                                "smoothing_process_noise",
                                                                "process_noise_rate_hz",
                                                                "adaptive_measurement_noise",
                                                                "adaptive_noise_window_s",
                                                                "smoothing_adaptive_noise",
                                                                "adaptive_noise_min_sigma_m",
                                                                "adaptive_noise_max_sigma_m",
                                                                "adaptive_noise_prior_samples",
                                                                "adaptive_noise_start_sigma_m"};
  return *kKeys;
}

absl::Status ApplyParam(const std::string& key, double value, pipeline::Options& options,
                        filters::ButterworthFilter::Options* butterworth) {
  if (key == "process_noise") {
    options.filter.model.process_noise = value;
  } else if (key == "smoothing_process_noise") {
    options.smoothing_process_noise = value;
  } else if (key == "process_noise_rate_hz") {
    options.process_noise_rate_hz = value;
  } else if (key == "adaptive_measurement_noise") {
    options.filter.adaptive_noise.measurement = value != 0.0;
  } else if (key == "adaptive_noise_window_s") {
    options.filter.adaptive_noise.window_s = value;
  } else if (key == "adaptive_noise_min_sigma_m") {
    options.filter.adaptive_noise.min_sigma_m = value;
  } else if (key == "adaptive_noise_start_sigma_m") {
    options.filter.adaptive_noise.start_sigma_m = value;
  } else if (key == "adaptive_noise_prior_samples") {
    options.filter.adaptive_noise.prior_samples = value;
  } else if (key == "adaptive_noise_max_sigma_m") {
    options.filter.adaptive_noise.max_sigma_m = value;
  } else if (key == "smoothing_adaptive_noise") {
    options.smoothing_adaptive_noise = value != 0.0;
  } else if (key == "measurement_sigma_m") {
    options.filter.measurement_noise = filters::MeasurementNoise::FromSigma(value);
  } else if (key == "velocity_window_frames") {
    options.filter.velocity_window_frames = static_cast<int>(std::lround(value));
  } else if (key == "band_margin_sigmas") {
    options.filter.band_margin_sigmas = value;
  } else if (key == "bone_window_frames") {
    options.bone_estimator.window_frames = static_cast<int>(std::lround(value));
  } else if (key == "population_size") {
    options.evolution.population_size = static_cast<int>(std::lround(value));
  } else if (key == "max_generations") {
    options.evolution.max_generations = static_cast<int>(std::lround(value));
  } else if (key == "stall_generations") {
    options.evolution.stall_generations = static_cast<int>(std::lround(value));
  } else if (key == "stall_tolerance") {
    options.evolution.stall_tolerance = value;
  } else if (key == "de_data_weight_m") {
    options.objective.data_weight_m = value;
  } else if (key == "scale_factor") {
    options.evolution.scale_factor = value;
  } else if (key == "crossover_rate") {
    options.evolution.crossover_rate = value;
  } else if (key == "min_cutoff_hz") {
    options.one_euro.min_cutoff_hz = value;
  } else if (key == "beta") {
    options.one_euro.beta = value;
  } else if (key == "derivative_cutoff_hz") {
    options.one_euro.derivative_cutoff_hz = value;
  } else if (key == "projection_feedback") {
    options.projection_feedback = value != 0.0;
  } else if (key == "bone_prior_weight") {
    options.bone_estimator.prior_weight = value;
  } else if (key == "bone_symmetry_weight") {
    options.bone_estimator.symmetry_weight = value;
  } else if (key == "bone_prior_sigma_m") {
    options.bone_estimator.prior_sample_sigma_m = value;
  } else if (key == "bone_range_guard_floor") {
    options.bone_estimator.range_guard_floor = value;
  } else if (key == "bone_range_guard") {
    options.bone_estimator.range_guard = value != 0.0;
  } else if (key == "missing_velocity_decay_s") {
    options.filter.missing_velocity_decay_s = value;
  } else if (key == "bone_gate_m") {
    options.bone_estimator.gate_m = value;
  } else if (key == "bone_debias_fraction") {
    options.bone_debias_fraction = value;
  } else if (key == "debias_bone_lengths") {
    options.debias_bone_lengths = value != 0.0;
  } else if (key == "projection_tolerance_m") {
    options.projection.tolerance_m = value;
  } else if (key == "projection_fast_iterations") {
    options.projection.fast_iterations = static_cast<int>(std::lround(value));
  } else if (key == "projection_accept_violation_m") {
    options.projection.accept_violation_m = value;
  } else if (key == "filter_method") {
    // The code of kFilterMethods (Parse turns a name into it).
    const int method = static_cast<int>(std::lround(value));
    if (method < 0 || method > 3) {
      return absl::InvalidArgumentError("filter_method must be kf, ekf, ukf or tkf (or 0..3)");
    }
    options.default_filter = kFilterMethods[method].filter;
  } else if (key == "cutoff_hz") {
    if (butterworth != nullptr) butterworth->cutoff_hz = value;
  } else {
    return absl::InvalidArgumentError(absl::StrCat("unknown parameter '", key, "'"));
  }
  return absl::OkStatus();
}

absl::StatusOr<Params> Params::Parse(const std::string& text, const std::string& origin) {
  Params params;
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
    const size_t dot = name.rfind('.');
    if (dot == absl::string_view::npos || dot == 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(where(), "expected 'method.key', got '", name, "'"));
    }
    const std::string method(name.substr(0, dot));
    const std::string key(name.substr(dot + 1));
    bool known = false;
    for (const std::string& k : Keys()) known = known || k == key;
    if (!known)
      return absl::InvalidArgumentError(absl::StrCat(where(), "unknown parameter '", key, "'"));
    const absl::string_view text = absl::StripAsciiWhitespace(sides[1]);
    if (key == "filter_method") {
      const std::optional<double> code = FilterMethodValue(text);
      if (!code) {
        return absl::InvalidArgumentError(absl::StrCat(
            where(), "filter_method must be kf, ekf, ukf or tkf (or 0..3), got '", text, "'"));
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
      const char* name = key == "filter_method" ? FilterMethodName(value) : nullptr;
      if (name != nullptr) {
        absl::StrAppendFormat(&text, "%s.%s = %s\n", method, key, name);
      } else {
        absl::StrAppendFormat(&text, "%s.%s = %.6g\n", method, key, value);
      }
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
