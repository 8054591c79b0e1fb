// OneEuroFilter: the 1€ filter of Casiez, Roussel and Vogel (CHI 2012), a
// peer baseline (algorithms.md §4.1): an adaptive first-order low-pass per
// scalar channel whose cutoff rises with the speed, timestamp-aware.
//
//   T_e = Δt from the timestamps (1/nominal rate when Δt ≤ 0)
//   α(f_c) = 1 / (1 + τ/T_e),   τ = 1/(2π f_c)
//   Ẋ_i  = (X_i − X̂_{i−1}) / T_e         (against the previous *filtered* value)
//   Ẋ̂_i  = α(d_cutoff) Ẋ_i + (1 − α(d_cutoff)) Ẋ̂_{i−1}      (Ẋ̂_0 = 0)
//   f_c  = min_cutoff + β |Ẋ̂_i|
//   X̂_i  = α(f_c) X_i + (1 − α(f_c)) X̂_{i−1}                (X̂_0 = X_0)
//
// Defaults are the reference implementation's (1 Hz, β = 0, 1 Hz). For
// poses it runs per coordinate, as the reference code does.
//
//   absl::StatusOr<OneEuroFilter> filter = OneEuroFilter::Create({});
//   OneEuroFilter::State state;
//   double smooth = filter->Filter(/*value=*/0.31, /*time_us=*/33333, state);
#ifndef MOCAP_CORE_FILTERS_ONE_EURO_FILTER_H_
#define MOCAP_CORE_FILTERS_ONE_EURO_FILTER_H_

#include <cstdint>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/field_visitor.h"
#include "core/motion/motion.h"

namespace mocap::filters {

class OneEuroFilter final {
 public:
  // Copyable value type.
  struct Options {
    double min_cutoff_hz = 1.0;         // f_c,min: lower removes more jitter, Hz
    double beta = 0.0;                  // speed coefficient: Hz per (unit/s), 1/m for metres
    double derivative_cutoff_hz = 1.0;  // cutoff of the speed estimate, Hz
    double nominal_rate_hz = 30.0;      // rate assumed when timestamps give no Δt, Hz

    // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("min_cutoff_hz", min_cutoff_hz);
      v("beta", beta);
      v("derivative_cutoff_hz", derivative_cutoff_hz);
      v("nominal_rate_hz", nominal_rate_hz);
    }

    absl::Status Validate() const;
  };

  // One channel's state: a plain value.
  struct State {
    bool initialized = false;
    double value = 0.0;       // X̂_{i−1}
    double derivative = 0.0;  // Ẋ̂_{i−1}, units/s
    int64_t time_us = 0;      // timestamp of the last sample
  };

  static absl::StatusOr<OneEuroFilter> Create(const Options& options);

  const Options& options() const { return options_; }

  // α(f_c) = 1/(1 + τ/T_e), τ = 1/(2π f_c).
  static double SmoothingFactor(double cutoff_hz, double dt_s);

  // Filters one sample taken at time_us; the first sample passes through.
  double Filter(double value, int64_t time_us, State& state) const;

 private:
  explicit OneEuroFilter(const Options& options) : options_(options) {}

  Options options_;
};

// Runs one 1€ filter per joint coordinate over the recording (timestamps from
// its frames). A missing joint sample (confidence ≤ 0, NaN/Inf) does not
// update its filters and repeats the last output; before a joint's first
// valid sample its output is NaN with confidence 0.
absl::StatusOr<motion::Recording> OneEuroFilterRecording(const motion::Recording& recording,
                                                         const OneEuroFilter::Options& options);

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_ONE_EURO_FILTER_H_
