#include "core/filters/noise_estimator.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace mocap::filters {
namespace {

constexpr double kClip = 3.0;            // c, in σ̂
constexpr double kClipMean = 0.9950073;  // κ = E[min(X², c²)], X ~ N(0, 1), c = 3
constexpr double kStepTolerance = 0.1;   // relative spread of the three steps

}  // namespace

absl::Status AdaptiveNoiseOptions::Validate() const {
  if (!(window_s > 0.0) || !std::isfinite(window_s)) {
    return absl::InvalidArgumentError(
        absl::StrCat("adaptive noise window_s must be finite and > 0, got ", window_s));
  }
  if (!(prior_samples >= 0.0) || !std::isfinite(prior_samples)) {
    return absl::InvalidArgumentError(
        absl::StrCat("adaptive noise prior_samples must be finite and >= 0, got ", prior_samples));
  }
  if (!(start_sigma_m >= 0.0) || !std::isfinite(start_sigma_m)) {
    return absl::InvalidArgumentError(
        absl::StrCat("adaptive noise start_sigma_m must be finite and >= 0, got ", start_sigma_m));
  }
  if (!(min_sigma_m > 0.0) || !(max_sigma_m >= min_sigma_m) || !std::isfinite(max_sigma_m)) {
    return absl::InvalidArgumentError(
        absl::StrCat("adaptive noise sigma bounds must satisfy 0 < min <= max < inf, got [",
                     min_sigma_m, ", ", max_sigma_m, "]"));
  }
  return absl::OkStatus();
}

NoiseEstimate InitialNoiseEstimate(const Eigen::Vector3d& variance_m2) {
  NoiseEstimate estimate;
  estimate.variance_m2 = variance_m2;
  return estimate;
}

void ObserveNoise(const AdaptiveNoiseOptions& options, const Eigen::Vector3d& z, double dt_s,
                  bool measured, NoiseEstimate& estimate) {
  if (!measured) {
    estimate.recent_count = 0;
    return;
  }
  if (estimate.recent_count == 3) {
    const double low = std::min({dt_s, estimate.recent_dt_s[0], estimate.recent_dt_s[1]});
    const double high = std::max({dt_s, estimate.recent_dt_s[0], estimate.recent_dt_s[1]});
    if (low > 0.0 && high <= low * (1.0 + kStepTolerance)) {
      const Eigen::Vector3d e = z - 3.0 * estimate.recent_m.col(0) +
                                3.0 * estimate.recent_m.col(1) - estimate.recent_m.col(2);
      const double window = options.window_s / ((dt_s + high + low) / 3.0);
      const double n = static_cast<double>(estimate.samples);
      const double rate = std::max(1.0 / (options.prior_samples + n + 1.0), 1.0 / window);
      const double low_variance = options.min_sigma_m * options.min_sigma_m;
      const double high_variance = options.max_sigma_m * options.max_sigma_m;
      for (int i = 0; i < 3; ++i) {
        double& v = estimate.variance_m2[i];
        const double sample = std::min(e[i] * e[i] / 20.0, kClip * kClip * v) / kClipMean;
        v = std::clamp(v + rate * (sample - v), low_variance, high_variance);
      }
      ++estimate.samples;
    }
  }
  estimate.recent_m.col(2) = estimate.recent_m.col(1);
  estimate.recent_m.col(1) = estimate.recent_m.col(0);
  estimate.recent_m.col(0) = z;
  estimate.recent_dt_s[1] = estimate.recent_dt_s[0];
  estimate.recent_dt_s[0] = dt_s;
  estimate.recent_count = std::min(estimate.recent_count + 1, 3);
}

}  // namespace mocap::filters
