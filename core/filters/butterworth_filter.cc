#include "core/filters/butterworth_filter.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/filters/output_recording.h"

namespace mocap::filters {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSqrt2 = 1.41421356237309504880;

// Direct form II transposed, started from the steady state of a constant input
// equal to signal[0] (the DC gain of the low-pass is 1).
Eigen::VectorXd RunBiquad(const Biquad& f, const Eigen::VectorXd& signal) {
  Eigen::VectorXd out(signal.size());
  if (signal.size() == 0) return out;
  const double c = signal[0];
  double z1 = c - f.b0 * c;  // steady state: y = c
  double z2 = f.b2 * c - f.a2 * c;
  for (Eigen::Index n = 0; n < signal.size(); ++n) {
    const double x = signal[n];
    const double y = f.b0 * x + z1;
    z1 = f.b1 * x - f.a1 * y + z2;
    z2 = f.b2 * x - f.a2 * y;
    out[n] = y;
  }
  return out;
}

}  // namespace

absl::Status ButterworthFilter::Options::Validate() const {
  if (!std::isfinite(cutoff_hz) || !(cutoff_hz > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("cutoff_hz must be finite and > 0, got ", cutoff_hz));
  }
  if (pad_samples < 0) {
    return absl::InvalidArgumentError(absl::StrCat("pad_samples must be ≥ 0, got ", pad_samples));
  }
  return absl::OkStatus();
}

absl::StatusOr<ButterworthFilter> ButterworthFilter::Create(double sample_rate_hz,
                                                            const Options& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  if (!std::isfinite(sample_rate_hz) || !(sample_rate_hz > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("sample_rate_hz must be finite and > 0, got ", sample_rate_hz));
  }
  if (!(options.cutoff_hz < 0.5 * sample_rate_hz)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "cutoff_hz ", options.cutoff_hz, " must be below Nyquist ", 0.5 * sample_rate_hz));
  }
  double K = std::tan(kPi * options.cutoff_hz / sample_rate_hz);  // prewarped cutoff
  // Cascade |H|⁴ = 1/2 at f*: (Ω*/K)⁴ = √2 − 1.
  if (options.correct_double_pass) K /= std::pow(kSqrt2 - 1.0, 0.25);
  return ButterworthFilter(sample_rate_hz, options, K);
}

ButterworthFilter::ButterworthFilter(double sample_rate_hz, const Options& options,
                                     double prewarped_cutoff)
    : sample_rate_hz_(sample_rate_hz), options_(options), prewarped_cutoff_(prewarped_cutoff) {
  // Bilinear transform of 1/(s² + √2 s + 1) with s = (1/K)(1 − z⁻¹)/(1 + z⁻¹).
  const double K = prewarped_cutoff_;
  const double K2 = K * K;
  const double a0 = 1.0 + kSqrt2 * K + K2;
  biquad_.b0 = K2 / a0;
  biquad_.b1 = 2.0 * K2 / a0;
  biquad_.b2 = K2 / a0;
  biquad_.a1 = 2.0 * (K2 - 1.0) / a0;
  biquad_.a2 = (1.0 - kSqrt2 * K + K2) / a0;
}

double ButterworthFilter::SinglePassPowerGain(double frequency_hz) const {
  const double ratio = std::tan(kPi * frequency_hz / sample_rate_hz_) / prewarped_cutoff_;
  return 1.0 / (1.0 + ratio * ratio * ratio * ratio);  // 1/(1 + (tan(ω/2)/K)⁴)
}

Eigen::VectorXd ButterworthFilter::Filter(const Eigen::VectorXd& signal) const {
  return RunBiquad(biquad_, signal);
}

Eigen::VectorXd ButterworthFilter::FiltFilt(const Eigen::VectorXd& signal) const {
  const Eigen::Index n = signal.size();
  if (n < 2) return signal;
  const Eigen::Index pad = std::min<Eigen::Index>(options_.pad_samples, n - 1);
  // Odd reflection: 2 x_0 − x_{pad..1}, x, 2 x_{n−1} − x_{n−2..n−1−pad}.
  Eigen::VectorXd extended(n + 2 * pad);
  for (Eigen::Index i = 0; i < pad; ++i) {
    extended[i] = 2.0 * signal[0] - signal[pad - i];
    extended[pad + n + i] = 2.0 * signal[n - 1] - signal[n - 2 - i];
  }
  extended.segment(pad, n) = signal;
  const Eigen::VectorXd forward = RunBiquad(biquad_, extended);
  const Eigen::VectorXd backward = RunBiquad(biquad_, forward.reverse().eval());
  return backward.reverse().segment(pad, n);
}

absl::StatusOr<motion::Recording> ButterworthFiltFiltRecording(
    const motion::Recording& recording, const ButterworthFilter::Options& options) {
  const int joint_count = recording.skeleton.joint_count();
  const Eigen::Index frame_count = recording.frame_count();
  double rate_hz = recording.nominal_rate_hz;
  if (!(rate_hz > 0.0) && frame_count > 1 && recording.duration_s() > 0.0) {
    rate_hz = static_cast<double>(frame_count - 1) / recording.duration_s();
  }
  absl::StatusOr<ButterworthFilter> filter = ButterworthFilter::Create(rate_hz, options);
  if (!filter.ok()) return filter.status();

  absl::StatusOr<motion::Recording> out = OutputRecording(recording, "butterworth");
  if (!out.ok()) return out.status();

  std::vector<Eigen::Index> valid;
  Eigen::VectorXd channel(frame_count);
  for (int j = 0; j < joint_count; ++j) {
    valid.clear();
    for (Eigen::Index k = 0; k < frame_count; ++k) {
      const motion::Frame& frame = recording.frames[k];
      if ((frame.confidence.size() == 0 || frame.confidence[j] > 0.0) &&
          frame.positions_m.col(j).allFinite()) {
        valid.push_back(k);
      }
    }
    if (valid.empty()) continue;
    for (int i = 0; i < 3; ++i) {
      // Linear interpolation over gaps, held before the first and after the last valid sample.
      size_t next = 0;
      for (Eigen::Index k = 0; k < frame_count; ++k) {
        while (next < valid.size() && valid[next] < k) ++next;
        if (next < valid.size() && valid[next] == k) {
          channel[k] = recording.frames[k].positions_m(i, j);
        } else if (next == 0) {
          channel[k] = recording.frames[valid.front()].positions_m(i, j);
        } else if (next == valid.size()) {
          channel[k] = recording.frames[valid.back()].positions_m(i, j);
        } else {
          const Eigen::Index k0 = valid[next - 1], k1 = valid[next];
          const double w = static_cast<double>(k - k0) / static_cast<double>(k1 - k0);
          channel[k] = (1.0 - w) * recording.frames[k0].positions_m(i, j) +
                       w * recording.frames[k1].positions_m(i, j);
        }
      }
      const Eigen::VectorXd smooth = filter->FiltFilt(channel);
      for (Eigen::Index k = 0; k < frame_count; ++k) out->frames[k].positions_m(i, j) = smooth[k];
    }
    for (Eigen::Index k = 0; k < frame_count; ++k) out->frames[k].confidence[j] = 1.0;
  }
  return out;
}

}  // namespace mocap::filters
