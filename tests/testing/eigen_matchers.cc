#include "tests/testing/eigen_matchers.h"

#include <cmath>

namespace mocap::testing {

::testing::AssertionResult MatricesNear(const Eigen::MatrixXd& actual,
                                        const Eigen::MatrixXd& expected, double tolerance) {
  if (actual.rows() != expected.rows() || actual.cols() != expected.cols()) {
    return ::testing::AssertionFailure()
           << "shape " << actual.rows() << "x" << actual.cols() << " != expected "
           << expected.rows() << "x" << expected.cols();
  }
  double worst = 0.0;
  Eigen::Index worst_row = 0, worst_col = 0;
  for (Eigen::Index c = 0; c < actual.cols(); ++c) {
    for (Eigen::Index r = 0; r < actual.rows(); ++r) {
      const double error = std::abs(actual(r, c) - expected(r, c));
      if (!(error <= worst) || std::isnan(error)) {
        worst = std::isnan(error) ? INFINITY : error;
        worst_row = r;
        worst_col = c;
      }
    }
  }
  if (worst <= tolerance) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "entry (" << worst_row << ", " << worst_col << ") is " << actual(worst_row, worst_col)
         << ", expected " << expected(worst_row, worst_col) << " (|error| " << worst
         << " > tolerance " << tolerance << ")";
}

}  // namespace mocap::testing
