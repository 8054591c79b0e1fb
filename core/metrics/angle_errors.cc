#include "core/metrics/angle_errors.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace mocap::metrics {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// (A1)-(A2) from the per-angle sums.
AngleErrors Finish(int frame_count, const Eigen::VectorXd& sum_squared_deg2,
                   const Eigen::VectorXi& counted) {
  AngleErrors errors;
  errors.frame_count = frame_count;
  errors.angle_count = static_cast<int>(counted.size());
  errors.counted = counted;
  errors.skipped = Eigen::VectorXi::Constant(counted.size(), frame_count) - counted;
  errors.rmse_deg.resize(counted.size());
  double sum_rmse_deg = 0.0;
  int angles_with_pairs = 0;
  for (int a = 0; a < counted.size(); ++a) {
    if (counted[a] == 0) {
      errors.rmse_deg[a] = kNaN;
      continue;
    }
    errors.rmse_deg[a] = std::sqrt(sum_squared_deg2[a] / counted[a]);  // (A1)
    sum_rmse_deg += errors.rmse_deg[a];
    ++angles_with_pairs;
  }
  errors.mean_rmse_deg = angles_with_pairs > 0 ? sum_rmse_deg / angles_with_pairs : kNaN;  // (A2)
  return errors;
}

}  // namespace

absl::StatusOr<AngleErrors> CompareAngles(const Eigen::MatrixXd& estimate_deg,
                                          const Eigen::MatrixXd& truth_deg) {
  if (estimate_deg.rows() != truth_deg.rows() || estimate_deg.cols() != truth_deg.cols()) {
    return absl::InvalidArgumentError(
        absl::StrCat("angle estimate is ", estimate_deg.rows(), "x", estimate_deg.cols(),
                     ", truth ", truth_deg.rows(), "x", truth_deg.cols(), " (frames x angles)"));
  }
  if (truth_deg.rows() == 0) return absl::InvalidArgumentError("no frames of angles to compare");
  const Eigen::ArrayXXd difference_deg = (estimate_deg - truth_deg).array();
  const Eigen::ArrayXXd valid =
      (estimate_deg.array().isFinite() && truth_deg.array().isFinite()).cast<double>();
  const Eigen::ArrayXXd squared_deg2 = (valid > 0.0).select(difference_deg.square(), 0.0);
  const Eigen::VectorXd sum_squared_deg2 = squared_deg2.colwise().sum().transpose().matrix();
  const Eigen::VectorXi counted = valid.colwise().sum().transpose().cast<int>().matrix();
  return Finish(static_cast<int>(truth_deg.rows()), sum_squared_deg2, counted);
}

AngleErrorAccumulator::AngleErrorAccumulator(int angle_count)
    : angle_count_(angle_count),
      sum_squared_deg2_(Eigen::VectorXd::Zero(angle_count)),
      counted_(Eigen::VectorXi::Zero(angle_count)) {}

absl::Status AngleErrorAccumulator::Add(const Eigen::VectorXd& estimate_deg,
                                        const Eigen::VectorXd& truth_deg) {
  if (estimate_deg.size() != angle_count_ || truth_deg.size() != angle_count_) {
    return absl::InvalidArgumentError(absl::StrCat("angle frame ", frame_count_, ": estimate has ",
                                                   estimate_deg.size(), " angles, truth ",
                                                   truth_deg.size(), ", expected ", angle_count_));
  }
  for (int a = 0; a < angle_count_; ++a) {
    if (!std::isfinite(estimate_deg[a]) || !std::isfinite(truth_deg[a])) continue;
    const double difference_deg = estimate_deg[a] - truth_deg[a];
    sum_squared_deg2_[a] += difference_deg * difference_deg;
    ++counted_[a];
  }
  ++frame_count_;
  return absl::OkStatus();
}

absl::StatusOr<AngleErrors> AngleErrorAccumulator::Result() const {
  if (frame_count_ == 0) {
    return absl::FailedPreconditionError("AngleErrorAccumulator: no frames added");
  }
  return Finish(frame_count_, sum_squared_deg2_, counted_);
}

}  // namespace mocap::metrics
