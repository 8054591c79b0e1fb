#include "core/filters/one_euro_filter.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/filters/output_recording.h"

namespace mocap::filters {
namespace {

constexpr double kPi = 3.14159265358979323846;

absl::Status PositiveFinite(const char* name, double value) {
  if (std::isfinite(value) && value > 0.0) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(name, " must be finite and > 0, got ", value));
}

}  // namespace

absl::Status OneEuroFilter::Options::Validate() const {
  if (absl::Status s = PositiveFinite("min_cutoff_hz", min_cutoff_hz); !s.ok()) return s;
  if (absl::Status s = PositiveFinite("derivative_cutoff_hz", derivative_cutoff_hz); !s.ok()) {
    return s;
  }
  if (absl::Status s = PositiveFinite("nominal_rate_hz", nominal_rate_hz); !s.ok()) return s;
  if (!std::isfinite(beta) || beta < 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("beta must be finite and ≥ 0, got ", beta));
  }
  return absl::OkStatus();
}

absl::StatusOr<OneEuroFilter> OneEuroFilter::Create(const Options& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  return OneEuroFilter(options);
}

double OneEuroFilter::SmoothingFactor(double cutoff_hz, double dt_s) {
  const double tau_s = 1.0 / (2.0 * kPi * cutoff_hz);  // τ = 1/(2π f_c)
  return 1.0 / (1.0 + tau_s / dt_s);                   // α = 1/(1 + τ/T_e)
}

double OneEuroFilter::Filter(double value, int64_t time_us, State& state) const {
  if (!state.initialized) {  // the first sample passes through, Ẋ̂ = 0
    state = State{true, value, 0.0, time_us};
    return value;
  }
  // The difference in uint64: it can exceed INT64_MAX (undefined in int64).
  const double dt_s = time_us > state.time_us
                          ? static_cast<double>(static_cast<uint64_t>(time_us) -
                                                static_cast<uint64_t>(state.time_us)) *
                                1e-6
                          : 1.0 / options_.nominal_rate_hz;
  const double derivative = (value - state.value) / dt_s;  // Ẋ_i
  const double alpha_d = SmoothingFactor(options_.derivative_cutoff_hz, dt_s);
  state.derivative = alpha_d * derivative + (1.0 - alpha_d) * state.derivative;  // Ẋ̂_i
  const double cutoff_hz = options_.min_cutoff_hz + options_.beta * std::abs(state.derivative);
  const double alpha = SmoothingFactor(cutoff_hz, dt_s);
  state.value = alpha * value + (1.0 - alpha) * state.value;  // X̂_i
  state.time_us = time_us;
  return state.value;
}

absl::StatusOr<motion::Recording> OneEuroFilterRecording(const motion::Recording& recording,
                                                         const OneEuroFilter::Options& options) {
  absl::StatusOr<OneEuroFilter> filter = OneEuroFilter::Create(options);
  if (!filter.ok()) return filter.status();
  const int joint_count = recording.skeleton.joint_count();
  std::vector<OneEuroFilter::State> states(static_cast<size_t>(joint_count) * 3);
  absl::StatusOr<motion::Recording> out = OutputRecording(recording, "one_euro");
  if (!out.ok()) return out.status();
  for (size_t k = 0; k < recording.frames.size(); ++k) {
    const motion::Frame& frame = recording.frames[k];
    motion::Frame& result = out->frames[k];
    for (int j = 0; j < joint_count; ++j) {
      const bool valid = (frame.confidence.size() == 0 || frame.confidence[j] > 0.0) &&
                         frame.positions_m.col(j).allFinite();
      for (int i = 0; i < 3; ++i) {
        OneEuroFilter::State& state = states[static_cast<size_t>(j) * 3 + i];
        if (valid) {
          result.positions_m(i, j) =
              filter->Filter(frame.positions_m(i, j), frame.capture_time_us, state);
        } else {
          result.positions_m(i, j) =
              state.initialized ? state.value : std::numeric_limits<double>::quiet_NaN();
        }
      }
      result.confidence[j] = states[static_cast<size_t>(j) * 3].initialized ? 1.0 : 0.0;
    }
  }
  return out;
}

}  // namespace mocap::filters
