#include "core/optimise/bone_length_estimator.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace mocap::optimise {
namespace {

// (E1) Median of values[0..n), reordering them.
double MedianInPlace(double* values, int n) {
  double* middle = values + n / 2;
  std::nth_element(values, middle, values + n);
  if (n % 2 == 1) return *middle;
  // Even n: the lower middle is the largest of the half before it.
  const double lower = *std::max_element(values, middle);
  return 0.5 * (lower + *middle);
}

}  // namespace

absl::Status BoneLengthEstimator::Options::Validate() const {
  if (window_frames < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("window_frames must be >= 1, got ", window_frames));
  }
  if (!(window_s >= 0.0 && std::isfinite(window_s))) {
    return absl::InvalidArgumentError(
        absl::StrCat("window_s must be finite and >= 0, got ", window_s));
  }
  if (!(gate_m > 0.0 && std::isfinite(gate_m))) {
    return absl::InvalidArgumentError(absl::StrCat("gate_m must be finite and > 0, got ", gate_m));
  }
  if (!(tracking_step_m > 0.0 && std::isfinite(tracking_step_m))) {
    return absl::InvalidArgumentError(
        absl::StrCat("tracking_step_m must be finite and > 0, got ", tracking_step_m));
  }
  return absl::OkStatus();
}

absl::StatusOr<BoneLengthEstimator> BoneLengthEstimator::Create(const skeleton::Skeleton& skeleton,
                                                                const Options& options,
                                                                double rate_hz) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  int window = options.window_frames;
  if (options.window_s > 0.0) {
    if (!(rate_hz > 0.0 && std::isfinite(rate_hz))) {
      return absl::InvalidArgumentError(
          absl::StrCat("window_s needs a rate_hz > 0, got ", rate_hz));
    }
    const double frames = std::ceil(options.window_s * rate_hz - 1e-9);  // 1 s · 30 Hz = 30
    if (frames > 1e6) {
      return absl::InvalidArgumentError(
          absl::StrCat("window of ", options.window_s, " s at ", rate_hz, " Hz is too long"));
    }
    window = std::max(1, static_cast<int>(frames));
  }
  return BoneLengthEstimator(skeleton, options, window);
}

BoneLengthEstimator::BoneLengthEstimator(const skeleton::Skeleton& skeleton, const Options& options,
                                         int window)
    : options_(options),
      joint_count_(skeleton.joint_count()),
      window_m_(Eigen::MatrixXd::Zero(window, skeleton.bone_count())),
      count_(skeleton.bone_count(), 0),
      lengths_m_(Eigen::VectorXd::Constant(skeleton.bone_count(),
                                           std::numeric_limits<double>::quiet_NaN())),
      sum_squared_m2_(Eigen::VectorXd::Zero(skeleton.bone_count())),
      sum_count_(skeleton.bone_count(), 0),
      scratch_(Eigen::VectorXd::Zero(window)),
      present_(skeleton.joint_count(), 0) {
  for (const skeleton::Bone& bone : skeleton.bones()) {
    parent_.push_back(bone.parent);
    child_.push_back(bone.child);
  }
}

void BoneLengthEstimator::Reset() {
  std::fill(count_.begin(), count_.end(), 0);
  sum_squared_m2_.setZero();
  std::fill(sum_count_.begin(), sum_count_.end(), 0);
  lengths_m_.setConstant(std::numeric_limits<double>::quiet_NaN());
  calibrated_bones_ = 0;
}

BoneLengthEstimator::State BoneLengthEstimator::ExportState() const {
  return State{window_m_, count_, lengths_m_, sum_squared_m2_, sum_count_};
}

absl::Status BoneLengthEstimator::ImportState(const State& state) {
  const int bones = bone_count();
  const int window = window_frames();
  if (state.window_m.rows() != window || state.window_m.cols() != bones ||
      static_cast<int>(state.count.size()) != bones || state.lengths_m.size() != bones ||
      state.sum_squared_m2.size() != bones || static_cast<int>(state.sum_count.size()) != bones) {
    return absl::InvalidArgumentError("BoneLengthEstimator state: shapes do not fit");
  }
  int calibrated = 0;
  for (int m = 0; m < bones; ++m) {
    if (state.count[m] < 0 || state.count[m] > window || state.sum_count[m] < 0) {
      return absl::InvalidArgumentError("BoneLengthEstimator state: count out of range");
    }
    if (state.count[m] == window) ++calibrated;
  }
  window_m_ = state.window_m;
  count_ = state.count;
  lengths_m_ = state.lengths_m;
  sum_squared_m2_ = state.sum_squared_m2;
  sum_count_ = state.sum_count;
  calibrated_bones_ = calibrated;
  return absl::OkStatus();
}

void BoneLengthEstimator::AddBone(int bone, double squared_m2) {
  const double length_m = std::sqrt(std::max(squared_m2, 0.0));
  const int window = window_frames();
  if (count_[bone] < window) {
    sum_squared_m2_[bone] += squared_m2;
    ++sum_count_[bone];
    window_m_(count_[bone], bone) = length_m;
    if (++count_[bone] == window) {
      scratch_ = window_m_.col(bone);
      lengths_m_[bone] = MedianInPlace(scratch_.data(), window);  // (E1)
      ++calibrated_bones_;
    }
    return;
  }
  if (options_.after_calibration == AfterCalibration::kRunningMean) {
    if (std::abs(length_m - lengths_m_[bone]) > options_.gate_m) return;
    sum_squared_m2_[bone] += squared_m2;
    ++sum_count_[bone];
    lengths_m_[bone] = std::sqrt(std::max(sum_squared_m2_[bone] / sum_count_[bone], 0.0));  // (E3)
    return;
  }
  if (options_.after_calibration == AfterCalibration::kTrackMedian) {
    const double difference = length_m - lengths_m_[bone];
    if (difference > 0.0) lengths_m_[bone] += options_.tracking_step_m;  // (E2)
    if (difference < 0.0) lengths_m_[bone] -= options_.tracking_step_m;
  }
}

void BoneLengthEstimator::Add(const motion::Positions& positions_m) {
  assert(positions_m.cols() == joint_count_);
  for (int m = 0; m < bone_count(); ++m) {
    const Eigen::Vector3d difference = positions_m.col(parent_[m]) - positions_m.col(child_[m]);
    if (!difference.allFinite()) continue;  // a joint of this bone is missing
    AddBone(m, difference.squaredNorm());
  }
}

void BoneLengthEstimator::Add(const motion::Positions& positions_m,
                              absl::Span<const Eigen::Matrix3d> covariances_m2, double bias_scale) {
  assert(positions_m.cols() == joint_count_);
  assert(static_cast<int>(covariances_m2.size()) == joint_count_);
  for (int m = 0; m < bone_count(); ++m) {
    const Eigen::Vector3d difference = positions_m.col(parent_[m]) - positions_m.col(child_[m]);
    if (!difference.allFinite()) continue;
    const double bias_m2 =
        bias_scale * (covariances_m2[parent_[m]].trace() + covariances_m2[child_[m]].trace());
    AddBone(m, difference.squaredNorm() - bias_m2);
  }
}

void BoneLengthEstimator::Add(const motion::Frame& frame) {
  assert(frame.positions_m.cols() == joint_count_);
  const bool has_confidence = frame.confidence.size() == joint_count_;
  for (int j = 0; j < joint_count_; ++j) {
    present_[j] =
        frame.positions_m.col(j).allFinite() && (!has_confidence || frame.confidence[j] > 0.0);
  }
  for (int m = 0; m < bone_count(); ++m) {
    if (!present_[parent_[m]] || !present_[child_[m]]) continue;
    AddBone(m,
            (frame.positions_m.col(parent_[m]) - frame.positions_m.col(child_[m])).squaredNorm());
  }
}

}  // namespace mocap::optimise
