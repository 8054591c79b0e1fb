// Measurement noise learned from the data as it streams: the adaptive half
// of FilterBank (FilterBank::Options::adaptive_noise).
//
// For a signal sampled at a constant step Δt, the third difference
//
//   e_k = z_k − 3 z_{k−1} + 3 z_{k−2} − z_{k−3}
//
// of white noise of variance σ² has variance (1 + 9 + 9 + 1) σ² = 20 σ²,
// while a smooth motion adds only about its jerk · Δt³ (at 30 Hz, 50 m/s³
// of jerk give 1.9 mm, against √20 σ = 2.2 cm of noise for σ = 5 mm). So
// s_k = e_k² / 20 is a nearly unbiased sample of σ² made from four
// measurements alone. Unlike an innovation-based (Sage–Husa) estimate it
// does not read the filter, so it cannot feed back on the filter's lag.
// Each axis keeps
//
//   σ̂² ← σ̂² + λ_k (min(s_k, c² σ̂²) / κ − σ̂²),
//
// Huber-clipped at c = 3, κ = E[min(X², 9)] = 0.99501 for X ~ N(0, 1) (so
// the estimate is unbiased under Gaussian noise, and a tracking glitch
// moves it by at most 9 σ̂² λ), with λ_k = max(1 / (n₀ + n_k), 1 / N): the
// starting value (the sensor profile's σ) counts as n₀ samples, then a
// running mean until n_k reaches N = window_s · rate, then an exponential
// window of N samples. A sample is taken only from four consecutive frames
// in which the joint was measured, with steps within 10 % of each other
// (the 1, −3, 3, −1 weights are exact only at a constant step). σ̂ stays
// in [min_sigma_m, max_sigma_m].
//
// Process noise is not estimated here: at the paper's 7 cm the motion's
// part of any difference is hundreds of times smaller than the noise's, so
// q stays the tuned one (docs/methods.md, "Noise from the data").
//
//   NoiseEstimate estimate = InitialNoiseEstimate(Eigen::Vector3d::Constant(0.02 * 0.02));
//   for each frame: ObserveNoise(options, z, dt_s, /*measured=*/true, estimate);
//   estimate.variance_m2;  // σ̂² per axis
#ifndef MOCAP_CORE_FILTERS_NOISE_ESTIMATOR_H_
#define MOCAP_CORE_FILTERS_NOISE_ESTIMATOR_H_

#include <cstdint>

#include "Eigen/Core"
#include "absl/status/status.h"

namespace mocap::filters {

struct AdaptiveNoiseOptions {
  bool measurement = false;    // learn each joint's R per axis from its data
  double window_s = 2.0;       // N = window_s · rate samples, > 0
  double prior_samples = 5.0;  // n₀: weight of the starting σ, in samples, ≥ 0
  double start_sigma_m = 0.0;  // the starting σ; 0: the bank's measurement_noise
  double min_sigma_m = 0.001;  // bounds of σ̂, 0 < min ≤ max
  double max_sigma_m = 0.5;

  template <class V>
  void VisitFields(V& v) {
    v("measurement", measurement);
    v("window_s", window_s);
    v("prior_samples", prior_samples);
    v("start_sigma_m", start_sigma_m);
    v("min_sigma_m", min_sigma_m);
    v("max_sigma_m", max_sigma_m);
  }

  absl::Status Validate() const;
};

// One joint's estimate and the measurements it needs. Plain value.
struct NoiseEstimate {
  Eigen::Vector3d variance_m2 = Eigen::Vector3d::Zero();  // σ̂² per axis
  Eigen::Matrix3d recent_m = Eigen::Matrix3d::Zero();  // z_{k−1}, z_{k−2}, z_{k−3} (columns)
  Eigen::Vector2d recent_dt_s = Eigen::Vector2d::Zero();  // the steps into z_{k−1} and z_{k−2}
  int recent_count = 0;  // consecutive measured frames held (≤ 3)
  int64_t samples = 0;   // n_k: third differences taken
};

// An estimate starting at variance_m2 with no sample taken.
NoiseEstimate InitialNoiseEstimate(const Eigen::Vector3d& variance_m2);

// One frame of a joint: measured, z is its measurement and dt_s the step
// since the previous frame; not measured, the run of consecutive
// measurements restarts.
void ObserveNoise(const AdaptiveNoiseOptions& options, const Eigen::Vector3d& z, double dt_s,
                  bool measured, NoiseEstimate& estimate);

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_NOISE_ESTIMATOR_H_
