// ButterworthFilter: a 2nd-order Butterworth low-pass biquad designed by the
// bilinear transform, run forwards then backwards (filtfilt, zero phase) over
// a whole signal — the Pose2Sim-style peer baseline (algorithms.md §4.2).
//
// Design (prewarped so the digital −3 dB point of one pass is f_c):
//   K = tan(π f_c / f_s),  a0 = 1 + √2 K + K²
//   b = K² [1, 2, 1] / a0,   a = [1, 2(K² − 1)/a0, (1 − √2 K + K²)/a0]
//   |H(e^{jω})|² = 1 / (1 + (tan(ω/2)/K)⁴),   ω = 2π f / f_s
// filtfilt squares that: the cascade gain is |H|², zero phase, and its −3 dB
// point is not f_c but ≈ 0.802 f_c (§4.2). correct_double_pass designs with
// K = tan(π f*/f_s)/(√2 − 1)^{1/4}, so the cascade is −3 dB at f* = cutoff_hz
// (Pose2Sim does not; off by default, to match it).
// Edges: odd reflection of pad_samples samples at both ends (scipy's
// padtype='odd', padlen = 3·max(len(a), len(b)) = 9), and each pass starts
// from the steady state of its first sample, so a constant passes unchanged.
//
//   absl::StatusOr<ButterworthFilter> lp = ButterworthFilter::Create(/*sample_rate_hz=*/30.0, {});
//   Eigen::VectorXd smooth = lp->FiltFilt(signal);
#ifndef MOCAP_CORE_FILTERS_BUTTERWORTH_FILTER_H_
#define MOCAP_CORE_FILTERS_BUTTERWORTH_FILTER_H_

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/motion/motion.h"

namespace mocap::filters {

// y_n = b0 x_n + b1 x_{n−1} + b2 x_{n−2} − a1 y_{n−1} − a2 y_{n−2}
struct Biquad {
  double b0 = 1.0, b1 = 0.0, b2 = 0.0;
  double a1 = 0.0, a2 = 0.0;
};

class ButterworthFilter final {
 public:
  // Copyable value type.
  struct Options {
    double cutoff_hz = 6.0;            // f_c (Pose2Sim default 6 Hz), < f_s/2, Hz
    bool correct_double_pass = false;  // make cutoff_hz the −3 dB point of the filtfilt cascade
    int pad_samples = 9;               // odd-reflection padding per end, ≥ 0 (capped at n − 1)

    // Every field once (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("cutoff_hz", cutoff_hz);
      v("correct_double_pass", correct_double_pass);
      v("pad_samples", pad_samples);
    }

    absl::Status Validate() const;
  };

  // INVALID_ARGUMENT for a sample rate ≤ 0, cutoff ≥ Nyquist or bad options.
  static absl::StatusOr<ButterworthFilter> Create(double sample_rate_hz, const Options& options);

  const Biquad& biquad() const { return biquad_; }
  double sample_rate_hz() const { return sample_rate_hz_; }
  // |H(e^{j2πf/f_s})|² of one pass, from the analytic form above.
  double SinglePassPowerGain(double frequency_hz) const;

  // One causal pass from the steady state of the first sample.
  Eigen::VectorXd Filter(const Eigen::VectorXd& signal) const;
  // Zero-phase forward–backward pass with odd edge padding.
  Eigen::VectorXd FiltFilt(const Eigen::VectorXd& signal) const;

 private:
  ButterworthFilter(double sample_rate_hz, const Options& options, double prewarped_cutoff);

  double sample_rate_hz_;
  Options options_;
  double prewarped_cutoff_;  // K
  Biquad biquad_;
};

// filtfilt per joint coordinate over a whole recording, at its nominal rate
// (or the mean rate of its timestamps when the nominal rate is 0). Missing
// samples (confidence ≤ 0, NaN/Inf) are linearly interpolated before
// filtering (held at the ends); a joint with no valid sample stays NaN with
// confidence 0.
absl::StatusOr<motion::Recording> ButterworthFiltFiltRecording(
    const motion::Recording& recording, const ButterworthFilter::Options& options);

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_BUTTERWORTH_FILTER_H_
