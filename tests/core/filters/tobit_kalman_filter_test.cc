#include "core/filters/tobit_kalman_filter.h"

#include <cmath>
#include <limits>
#include <random>

#include "Eigen/Cholesky"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kInf = std::numeric_limits<double>::infinity();

struct MonteCarloMoments {
  double p_low, p_high, p_uncensored;
  double uncensored_mean, uncensored_variance, expected_measurement;
  // Standard errors of each estimate.
  double se_p_low, se_p_high, se_p_uncensored, se_uncensored_mean, se_uncensored_variance,
      se_expected_measurement;
};

// Independent estimate: draw y* ~ N(μ, σ²), censor it as eq. 9, and average.
MonteCarloMoments Simulate(double mu, double sigma, const AxisBand& band, int draws,
                           uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> latent(mu, sigma);
  int64_t low = 0, high = 0;
  double sum_y = 0, sum_y2 = 0, sum_u = 0, sum_u2 = 0;
  int64_t uncensored = 0;
  for (int n = 0; n < draws; ++n) {
    const double y_star = latent(rng);
    double y = y_star;
    if (y_star <= band.lower_m) {
      ++low;
      y = band.lower_m;
    } else if (y_star >= band.upper_m) {
      ++high;
      y = band.upper_m;
    } else {
      ++uncensored;
      sum_u += y_star;
      sum_u2 += y_star * y_star;
    }
    sum_y += y;
    sum_y2 += y * y;
  }
  MonteCarloMoments m;
  const double n = draws;
  m.p_low = low / n;
  m.p_high = high / n;
  m.p_uncensored = uncensored / n;
  m.uncensored_mean = sum_u / uncensored;
  m.uncensored_variance = sum_u2 / uncensored - m.uncensored_mean * m.uncensored_mean;
  m.expected_measurement = sum_y / n;
  m.se_p_low = std::sqrt(m.p_low * (1 - m.p_low) / n);
  m.se_p_high = std::sqrt(m.p_high * (1 - m.p_high) / n);
  m.se_p_uncensored = std::sqrt(m.p_uncensored * (1 - m.p_uncensored) / n);
  m.se_uncensored_mean = std::sqrt(m.uncensored_variance / uncensored);
  // SE of a sample variance ≈ σ² √(2/n) for near-normal data; the truncated
  // normal has lighter tails, so this is conservative.
  m.se_uncensored_variance = m.uncensored_variance * std::sqrt(2.0 / uncensored);
  m.se_expected_measurement =
      std::sqrt((sum_y2 / n - m.expected_measurement * m.expected_measurement) / n);
  return m;
}

TEST(TobitMoments, MatchSeededMonteCarloWithinFourStandardErrors) {
  struct Case {
    double mu, sigma;
    AxisBand band;
  };
  const Case cases[] = {
      {0.3, 0.7, AxisBand{-0.5, 1.0}},    // algorithms.md §1.3 case
      {0.0, 1.0, AxisBand{0.5, 2.0}},     // prediction below the band
      {1.0, 0.07, AxisBand{0.95, kInf}},  // one-sided, lower censoring only
      {2.0, 0.5, AxisBand{-kInf, 1.8}},   // one-sided, mostly censored high
  };
  uint64_t seed = 100;
  for (const Case& c : cases) {
    const TobitMoments m = ComputeTobitMoments(c.mu, c.sigma, c.band);
    const MonteCarloMoments mc = Simulate(c.mu, c.sigma, c.band, 400000, ++seed);
    SCOPED_TRACE(::testing::Message() << "mu " << c.mu << " sigma " << c.sigma << " band ["
                                      << c.band.lower_m << ", " << c.band.upper_m << "]");
    EXPECT_NEAR(m.p_low, mc.p_low, 4 * mc.se_p_low + 1e-12);
    EXPECT_NEAR(m.p_high, mc.p_high, 4 * mc.se_p_high + 1e-12);
    EXPECT_NEAR(m.p_uncensored, mc.p_uncensored, 4 * mc.se_p_uncensored);
    EXPECT_NEAR(m.p_low + m.p_high + m.p_uncensored, 1.0, 1e-15);
    EXPECT_NEAR(m.uncensored_mean_m, mc.uncensored_mean, 4 * mc.se_uncensored_mean);
    EXPECT_NEAR(m.truncated_variance_m2, mc.uncensored_variance, 4 * mc.se_uncensored_variance);
    EXPECT_NEAR(m.expected_measurement_m, mc.expected_measurement, 4 * mc.se_expected_measurement);
  }
}

TEST(TobitMoments, MatchTheReferenceValueOfAlgorithmsMd) {
  // algorithms.md §1.3: μ = 0.3, σ = 0.7, [−0.5, 1.0] gives E[y] = 0.28578 (formula).
  const TobitMoments m = ComputeTobitMoments(0.3, 0.7, AxisBand{-0.5, 1.0});
  EXPECT_NEAR(m.expected_measurement_m, 0.28578, 5e-6);
}

TEST(TobitMoments, OneSidedCaseIsTheLowerCensoredClosedForm) {
  // [S3] TKF.m, lower censoring only: λ' = φ(α)/(1 − Φ(α)), Var = σ²(1 − λ'(λ' − α)),
  // E[y*|unc] = μ + σλ'.
  const double mu = 0.2, sigma = 0.1, lower = 0.15;
  const TobitMoments m = ComputeTobitMoments(mu, sigma, AxisBand{lower, kInf});
  const double alpha = (lower - mu) / sigma;
  const double mills = StandardNormalPdf(alpha) / (1.0 - StandardNormalCdf(alpha));
  EXPECT_NEAR(m.lambda, mills, 1e-14);
  EXPECT_NEAR(m.uncensored_mean_m, mu + sigma * mills, 1e-14);
  EXPECT_NEAR(m.truncated_variance_m2, sigma * sigma * (1.0 - mills * (mills - alpha)), 1e-14);
  EXPECT_EQ(m.p_high, 0.0);
}

TEST(TobitMoments, ClampStandardisedThresholdsAtEight) {
  const TobitMoments far = ComputeTobitMoments(0.0, 1.0, AxisBand{-30.0, 30.0});
  EXPECT_EQ(far.alpha, -8.0);
  EXPECT_EQ(far.beta, 8.0);
  EXPECT_TRUE(std::isfinite(far.expected_measurement_m));
  EXPECT_NEAR(far.p_uncensored, 1.0, 1e-14);
}

TEST(TobitKalmanFilter, EqualsKalmanFilterWhenThresholdsAreInfinite) {
  // §1.3 sanity check: T = ±∞ gives p_U = 1, λ = 0, R_trunc = R, i.e. the KF.
  const TobitKalmanFilter tkf = *TobitKalmanFilter::Create({});
  std::mt19937_64 rng(17);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    AxisState predicted;
    predicted.x << normal(rng), normal(rng);
    const double a = 0.001 + 0.01 * std::abs(normal(rng)), c = 0.01 + std::abs(normal(rng));
    const double b = 0.5 * std::sqrt(a * c) * std::tanh(normal(rng));
    predicted.P << a, b, b, c;
    const double z = normal(rng);
    const AxisUpdate t = tkf.Update(predicted, z, 0.0049, AxisBand{});
    const AxisUpdate k = KalmanUpdateAxis(predicted, z, 0.0049);
    EXPECT_TRUE(MatricesNear(t.state.x, k.state.x, 1e-12));
    EXPECT_TRUE(MatricesNear(t.state.P, k.state.P, 1e-12));
    EXPECT_FALSE(t.clipped || t.coasted);
  }
}

TEST(TobitKalmanFilter, UpdateIsAlliksMatrixForm) {
  // eq. 13, 16, 17 written with matrices here: R_XY = P⁻Hᵀ P_unc, R_YY =
  // P_unc H P⁻ Hᵀ P_unc + R_trunc, K = R_XY R_YY⁻¹, x̂ = x⁻ + K(ρ − E[y]),
  // P = (I − K P_unc H) P⁻; ρ = clip(z).
  const TobitKalmanFilter tkf = *TobitKalmanFilter::Create({});
  AxisState predicted;
  predicted.x << 1.02, 0.4;
  predicted.P << 0.003, 0.02, 0.02, 0.5;
  const AxisBand band{0.95, 1.06};
  const double r = 0.0049;
  for (const double z : {0.9, 1.0, 1.2}) {
    const AxisUpdate u = tkf.Update(predicted, z, r, band);
    const TobitMoments m = ComputeTobitMoments(predicted.x[0], std::sqrt(r), band);
    const Eigen::RowVector2d H(1.0, 0.0);
    const Eigen::Matrix<double, 1, 1> P_unc = Eigen::Matrix<double, 1, 1>::Constant(m.p_uncensored);
    const Eigen::Vector2d R_XY = predicted.P * H.transpose() * P_unc;
    const Eigen::Matrix<double, 1, 1> R_YY =
        P_unc * H * predicted.P * H.transpose() * P_unc +
        Eigen::Matrix<double, 1, 1>::Constant(m.truncated_variance_m2);
    const Eigen::Vector2d K = R_YY.ldlt().solve(R_XY.transpose()).transpose();
    const double rho = std::min(std::max(z, band.lower_m), band.upper_m);
    const Eigen::Vector2d x = predicted.x + K * (rho - m.expected_measurement_m);
    const Eigen::Matrix2d P = (Eigen::Matrix2d::Identity() - K * P_unc * H) * predicted.P;
    EXPECT_TRUE(MatricesNear(u.state.x, x, 1e-14)) << "z " << z;
    EXPECT_TRUE(MatricesNear(u.state.P, P, 1e-14)) << "z " << z;
    EXPECT_EQ(u.clipped, z < band.lower_m || z > band.upper_m);
  }
}

TEST(TobitKalmanFilter, CoastsWhenThePredictionIsFarOutsideTheBand) {
  // §1.5 item 4: p_U < 1e-9 → no measurement, x̂ = x⁻, P = P⁻.
  const TobitKalmanFilter tkf = *TobitKalmanFilter::Create({});
  AxisState predicted;
  predicted.x << 2.0, 0.0;
  predicted.P << 0.003, 0.0, 0.0, 0.5;
  const AxisUpdate u = tkf.Update(predicted, 1.0, 0.0049, AxisBand{0.9, 1.1});  // 13σ below
  EXPECT_TRUE(u.coasted);
  EXPECT_TRUE(u.clipped == false);
  EXPECT_TRUE(MatricesNear(u.state.x, predicted.x, 0.0));
  EXPECT_TRUE(MatricesNear(u.state.P, predicted.P, 0.0));
  // 4σ outside still updates (p_U ≈ 3e-5).
  EXPECT_FALSE(tkf.Update(predicted, 1.0, 0.0049, AxisBand{1.6, 1.72}).coasted);
}

TEST(TobitKalmanFilterOptions, ValidateRejectsOutOfRange) {
  TobitKalmanFilter::Options options;
  options.min_uncensored_probability = 1.0;
  EXPECT_THAT(TobitKalmanFilter::Create(options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("min_uncensored")));
  options = {};
  options.max_abs_z = 0.0;
  EXPECT_THAT(TobitKalmanFilter::Create(options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max_abs_z")));
}

}  // namespace
}  // namespace mocap::filters
