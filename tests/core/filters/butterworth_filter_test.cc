#include "core/filters/butterworth_filter.h"

#include <cmath>
#include <complex>

#include "Eigen/Cholesky"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/filters/filter_test_util.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

// |H(e^{jω})|² evaluated from the biquad's coefficients (independent of the
// analytic form the filter reports).
double PowerGainFromCoefficients(const Biquad& f, double frequency_hz, double rate_hz) {
  const std::complex<double> z1 = std::polar(1.0, -2.0 * kPi * frequency_hz / rate_hz);
  const std::complex<double> h =
      (f.b0 + f.b1 * z1 + f.b2 * z1 * z1) / (1.0 + f.a1 * z1 + f.a2 * z1 * z1);
  return std::norm(h);
}

// Least-squares amplitude and phase of a sinusoid of frequency f over samples [from, to).
void FitSinusoid(const Eigen::VectorXd& y, double f, double rate, int from, int to,
                 double* amplitude, double* phase) {
  Eigen::MatrixXd A(to - from, 2);
  for (int n = from; n < to; ++n) {
    A(n - from, 0) = std::sin(2.0 * kPi * f * n / rate);
    A(n - from, 1) = std::cos(2.0 * kPi * f * n / rate);
  }
  const Eigen::Vector2d c =
      (A.transpose() * A).ldlt().solve(A.transpose() * y.segment(from, to - from));
  *amplitude = c.norm();
  *phase = std::atan2(c[1], c[0]);
}

Eigen::VectorXd Sinusoid(double f, double rate, int n) {
  Eigen::VectorXd x(n);
  for (int k = 0; k < n; ++k) x[k] = std::sin(2.0 * kPi * f * k / rate);
  return x;
}

TEST(ButterworthFilter, CoefficientsHaveTheAnalyticButterworthResponse) {
  const ButterworthFilter lp = *ButterworthFilter::Create(30.0, {});
  const Biquad& f = lp.biquad();
  // DC gain 1, and |H|² = 1/(1 + (tan(πf/fs)/tan(πfc/fs))⁴) at every frequency.
  EXPECT_NEAR((f.b0 + f.b1 + f.b2) / (1.0 + f.a1 + f.a2), 1.0, 1e-14);
  for (const double hz : {0.5, 3.0, 6.0, 9.0, 14.0}) {
    const double analytic =
        1.0 / (1.0 + std::pow(std::tan(kPi * hz / 30.0) / std::tan(kPi * 6.0 / 30.0), 4.0));
    EXPECT_NEAR(PowerGainFromCoefficients(f, hz, 30.0), analytic, 1e-12) << hz << " Hz";
    EXPECT_NEAR(lp.SinglePassPowerGain(hz), analytic, 1e-14) << hz << " Hz";
  }
  EXPECT_NEAR(lp.SinglePassPowerGain(6.0), 0.5, 1e-14);  // −3 dB at f_c for one pass
}

TEST(ButterworthFilter, FiltFiltPassesLowFrequenciesWithZeroPhase) {
  const ButterworthFilter lp = *ButterworthFilter::Create(30.0, {});
  const Eigen::VectorXd x = Sinusoid(1.0, 30.0, 600);
  const Eigen::VectorXd y = lp.FiltFilt(x);
  double amplitude = 0, phase = 0;
  FitSinusoid(y, 1.0, 30.0, 60, 540, &amplitude, &phase);
  // Cascade amplitude gain = |H|² (two passes of |H|); 1 Hz ≪ 6 Hz.
  EXPECT_NEAR(amplitude, lp.SinglePassPowerGain(1.0), 1e-3);
  EXPECT_GT(amplitude, 0.99);
  EXPECT_NEAR(phase, 0.0, 1e-3);  // zero phase: no lag
  // One causal pass has the usual phase lag.
  FitSinusoid(lp.Filter(x), 1.0, 30.0, 60, 540, &amplitude, &phase);
  EXPECT_LT(phase, -0.1);
}

TEST(ButterworthFilter, FiltFiltAttenuatesHighFrequenciesByTheSquaredResponse) {
  const ButterworthFilter lp = *ButterworthFilter::Create(30.0, {});
  for (const double hz : {8.0, 10.0, 12.0}) {
    const Eigen::VectorXd y = lp.FiltFilt(Sinusoid(hz, 30.0, 900));
    double amplitude = 0, phase = 0;
    FitSinusoid(y, hz, 30.0, 90, 810, &amplitude, &phase);
    const double expected = lp.SinglePassPowerGain(hz);  // |H|² of the cascade
    EXPECT_NEAR(amplitude, expected, 0.02 * expected + 1e-5) << hz << " Hz";
  }
}

TEST(ButterworthFilter, DoublePassCorrectionPutsTheCascadeMinus3dBAtTheCutoff) {
  // §4.2: uncorrected, the cascade is −3 dB at ≈ 0.802 f_c; corrected, at f_c.
  ButterworthFilter::Options options;
  options.cutoff_hz = 5.0;
  const ButterworthFilter plain = *ButterworthFilter::Create(100.0, options);
  options.correct_double_pass = true;
  const ButterworthFilter corrected = *ButterworthFilter::Create(100.0, options);
  EXPECT_NEAR(corrected.SinglePassPowerGain(5.0), std::sqrt(0.5), 1e-12);  // |H|⁴ = 1/2
  EXPECT_NEAR(plain.SinglePassPowerGain(5.0), 0.5, 1e-12);
  // The uncorrected cascade's −3 dB point, by bisection, against the closed
  // form f = (f_s/π)·atan(tan(π f_c/f_s)·(√2 − 1)^{1/4}) of the digital design;
  // as f_s → ∞ it tends to the analog 0.802·f_c of §4.2.
  for (const double rate : {100.0, 2000.0}) {
    ButterworthFilter::Options plain_options;
    plain_options.cutoff_hz = 5.0;
    const ButterworthFilter lp = *ButterworthFilter::Create(rate, plain_options);
    double lo = 0.1, hi = 5.0;
    for (int i = 0; i < 60; ++i) {
      const double mid = 0.5 * (lo + hi);
      (lp.SinglePassPowerGain(mid) > std::sqrt(0.5) ? lo : hi) = mid;
    }
    const double closed_form =
        rate / kPi * std::atan(std::tan(kPi * 5.0 / rate) * std::pow(std::sqrt(2.0) - 1.0, 0.25));
    EXPECT_NEAR(lo, closed_form, 1e-9) << rate << " Hz";
    if (rate > 1000.0) {
      EXPECT_NEAR(lo / 5.0, 0.802, 1e-3);
    }
  }
}

TEST(ButterworthFilter, ConstantsAndLinesPassUnchangedAtTheEdges) {
  // Steady-state initial conditions plus odd padding: a constant and a ramp
  // (which the odd reflection continues exactly) come out unchanged.
  const ButterworthFilter lp = *ButterworthFilter::Create(30.0, {});
  const Eigen::VectorXd constant = Eigen::VectorXd::Constant(50, 1.7);
  EXPECT_TRUE(::mocap::testing::MatricesNear(lp.FiltFilt(constant), constant, 1e-12));
  Eigen::VectorXd ramp(50);
  for (int k = 0; k < 50; ++k) ramp[k] = 0.3 + 0.01 * k;
  EXPECT_TRUE(::mocap::testing::MatricesNear(lp.FiltFilt(ramp), ramp, 5e-3));
}

TEST(ButterworthFilter, RecordingInterpolatesGapsAndRejectsBadCutoffs) {
  testing::SineTakeOptions take_options;
  take_options.frame_count = 60;
  take_options.noise_sigma_m = 0.0;
  testing::SyntheticTake take = testing::MakeSineTake(take_options);
  for (int k = 20; k < 25; ++k) take.recording.frames[k].confidence[0] = 0.0;
  for (motion::Frame& frame : take.recording.frames) frame.confidence[5] = 0.0;
  absl::StatusOr<motion::Recording> out = ButterworthFiltFiltRecording(take.recording, {});
  ASSERT_THAT(out, IsOk());
  EXPECT_TRUE(std::isfinite(out->frames[22].positions_m(0, 0)));
  // The gap 20..24 is bridged by the straight line from frame 19 to frame 25.
  const double interpolated = take.recording.frames[19].positions_m(0, 0) +
                              (3.0 / 6.0) * (take.recording.frames[25].positions_m(0, 0) -
                                             take.recording.frames[19].positions_m(0, 0));
  EXPECT_NEAR(out->frames[22].positions_m(0, 0), interpolated, 0.01);
  EXPECT_TRUE(std::isnan(out->frames[22].positions_m(0, 5)));
  EXPECT_EQ(out->frames[22].confidence[5], 0.0);
  ButterworthFilter::Options bad;
  bad.cutoff_hz = 15.0;  // Nyquist at 30 Hz
  EXPECT_THAT(ButterworthFiltFiltRecording(take.recording, bad),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("Nyquist")));
}

}  // namespace
}  // namespace mocap::filters
