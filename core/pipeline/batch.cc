#include "core/pipeline/batch.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/filters/filter_bank.h"
#include "core/filters/rts_smoother.h"
#include "core/optimise/bone_length_estimator.h"
#include "core/optimise/bone_projection.h"
#include "core/pipeline/refined_frame.h"

namespace mocap::pipeline {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Median(std::vector<double> values) {
  if (values.empty()) return kNaN;
  const size_t middle = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + middle, values.end());
  double median = values[middle];
  if (values.size() % 2 == 0) {
    median = 0.5 * (median + *std::max_element(values.begin(), values.begin() + middle));
  }
  return median;
}

// Per-bone median length over every frame where both joints are finite.
Eigen::VectorXd MedianBoneLengths(const skeleton::Skeleton& skeleton,
                                  const std::vector<motion::Positions>& poses) {
  Eigen::VectorXd lengths(skeleton.bone_count());
  std::vector<double> samples;
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    samples.clear();
    const skeleton::Bone& bone = skeleton.bones()[m];
    for (const motion::Positions& pose : poses) {
      const double length = (pose.col(bone.child) - pose.col(bone.parent)).norm();
      if (std::isfinite(length)) samples.push_back(length);
    }
    lengths[m] = Median(samples);
  }
  return lengths;
}

// Results of a peer smoother: positions only, a constant σ.
absl::StatusOr<std::vector<RefinedFrame>> FromPositions(const motion::Recording& smoothed,
                                                        const Options& options) {
  absl::StatusOr<angles::JointAngles> joint_angles =
      angles::JointAngles::Create(smoothed.skeleton, options.angles);
  if (!joint_angles.ok()) return joint_angles.status();
  const int J = smoothed.skeleton.joint_count();
  const std::vector<Eigen::Matrix3d> covariances(
      J, Eigen::Matrix3d::Identity() * options.filter.measurement_noise.variances_m2.mean());
  const Eigen::VectorXd unknown = Eigen::VectorXd::Constant(smoothed.skeleton.bone_count(), kNaN);
  std::vector<RefinedFrame> out(smoothed.frames.size());
  for (size_t k = 0; k < smoothed.frames.size(); ++k) {
    out[k].sequence = k;
    out[k].capture_time_us = smoothed.frames[k].capture_time_us;
    FillRefinedFrame(smoothed.skeleton, *joint_angles, smoothed.frames[k].positions_m, covariances,
                     unknown, out[k]);
  }
  return out;
}

// Ours: forward TKF + projection feedback, full RTS, projection of the
// smoothed poses onto whole-recording bone lengths.
absl::StatusOr<std::vector<RefinedFrame>> Offline(const motion::Recording& recording,
                                                  const Options& streaming) {
  const skeleton::Skeleton& skeleton = recording.skeleton;
  const int J = skeleton.joint_count();
  const size_t K = recording.frames.size();
  Options options = streaming;
  options.method = Method::kDefault;
  options.lag_ms = 0;
  if (absl::Status valid = options.Validate(skeleton); !valid.ok()) return valid;
  options.filter.model.nominal_rate_hz = options.nominal_rate_hz;
  options.filter.method = options.default_filter;
  absl::StatusOr<filters::FilterBank> bank = filters::FilterBank::Create(J, options.filter);
  if (!bank.ok()) return bank.status();
  absl::StatusOr<optimise::BoneProjection> projection =
      optimise::BoneProjection::Create(skeleton, options.projection);
  if (!projection.ok()) return projection.status();
  absl::StatusOr<optimise::BoneLengthEstimator> estimator = optimise::BoneLengthEstimator::Create(
      skeleton, options.bone_estimator, options.nominal_rate_hz);
  if (!estimator.ok()) return estimator.status();
  absl::StatusOr<angles::JointAngles> joint_angles =
      angles::JointAngles::Create(skeleton, options.angles);
  if (!joint_angles.ok()) return joint_angles.status();

  Eigen::VectorXd given = Eigen::VectorXd::Constant(skeleton.bone_count(), kNaN);
  if (options.bone_lengths == BoneLengthSource::kGiven) {
    given = Eigen::Map<const Eigen::VectorXd>(options.reference_bone_lengths_m.data(),
                                              skeleton.bone_count());
  }

  // Forward pass, keeping every joint axis's filter history.
  std::vector<std::vector<filters::AxisFilterStep>> history(
      3 * J, std::vector<filters::AxisFilterStep>(K));
  std::vector<char> initialized(K * J, 0);
  filters::BankState state = bank->InitialState();
  std::vector<Eigen::Matrix3d> covariances(J);
  motion::Positions masked(3, J);
  std::vector<motion::Positions> raw_poses;
  for (size_t k = 0; k < K; ++k) {
    const motion::Frame& frame = recording.frames[k];
    if (absl::Status stepped = bank->Step(frame, state); !stepped.ok()) return stepped;
    motion::Positions estimate = filters::FilteredPositions(state);
    for (int j = 0; j < J; ++j) covariances[j] = state.joints[j].position_covariance_m2();
    for (int j = 0; j < J; ++j) {
      masked.col(j) = bank->IsMissing(frame, j) ? Eigen::Vector3d::Constant(kNaN)
                      : options.bone_lengths == BoneLengthSource::kFromRaw
                          ? Eigen::Vector3d(frame.positions_m.col(j))
                          : Eigen::Vector3d(estimate.col(j));
    }
    if (options.bone_lengths == BoneLengthSource::kFromRaw) raw_poses.push_back(masked);
    if (options.debias_bone_lengths && options.bone_lengths == BoneLengthSource::kFromFilter) {
      estimator->Add(masked, covariances);
    } else {
      estimator->Add(masked);
    }
    const Eigen::VectorXd& reference =
        options.bone_lengths == BoneLengthSource::kGiven ? given : estimator->lengths_m();
    if (options.projection_feedback && reference.array().isFinite().any() &&
        estimate.array().isFinite().all()) {
      projection->Project(estimate, covariances, reference, &estimate);
      (void)bank->SetPositions(estimate, state);
    }
    for (int j = 0; j < J; ++j) {
      const filters::JointState& joint = state.joints[j];
      initialized[k * J + j] = joint.initialized;
      for (int i = 0; i < 3; ++i) {
        filters::AxisFilterStep& step = history[3 * j + i][k];
        step.filtered = joint.axes[i];
        step.transition = state.last_transition;
        step.process_noise = state.last_process_noise;
        step.restart = joint.restarted || !joint.initialized;
      }
    }
  }

  // Backward pass: the exact RTS smoother per joint axis.
  std::vector<motion::Positions> poses(K, motion::Positions::Constant(3, J, kNaN));
  std::vector<std::vector<Eigen::Matrix3d>> pose_covariances(
      K, std::vector<Eigen::Matrix3d>(J, Eigen::Matrix3d::Zero()));
  for (int j = 0; j < J; ++j) {
    for (int i = 0; i < 3; ++i) {
      const std::vector<filters::AxisState> smoothed = filters::RtsSmoothAxis(history[3 * j + i]);
      for (size_t k = 0; k < K; ++k) {
        if (!initialized[k * J + j]) continue;
        poses[k](i, j) = smoothed[k].x[0];
        pose_covariances[k][j](i, i) = smoothed[k].P(0, 0);
      }
    }
  }

  // Bone lengths from the whole recording, then every pose projected.
  const Eigen::VectorXd reference = options.bone_lengths == BoneLengthSource::kGiven ? given
                                    : options.bone_lengths == BoneLengthSource::kFromRaw
                                        ? MedianBoneLengths(skeleton, raw_poses)
                                        : MedianBoneLengths(skeleton, poses);
  std::vector<RefinedFrame> out(K);
  for (size_t k = 0; k < K; ++k) {
    if (poses[k].array().isFinite().all() && reference.array().isFinite().any()) {
      projection->Project(poses[k], pose_covariances[k], reference, &poses[k]);
    }
    out[k].sequence = k;
    out[k].capture_time_us = recording.frames[k].capture_time_us;
    FillRefinedFrame(skeleton, *joint_angles, poses[k], pose_covariances[k], reference, out[k]);
  }
  return out;
}

}  // namespace

Options DefaultOfflineStreamingOptions() {
  Options options = DefaultOptions({Method::kDefault, BoneLengthSource::kFromFilter});
  options.projection_feedback = false;
  options.filter.model.process_noise = 100.0;  // tuned as DefaultOptions says
  return options;
}

OfflineOptions DefaultOfflineOptions(OfflineMethod method) {
  OfflineOptions options;
  options.method = method;
  if (method == OfflineMethod::kRts) options.streaming.filter.model.process_noise = 84.0;
  if (method == OfflineMethod::kButterworth) options.butterworth.cutoff_hz = 2.1;
  return options;
}

absl::StatusOr<std::vector<RefinedFrame>> RefineRecording(const motion::Recording& recording,
                                                          const Options& options) {
  absl::StatusOr<Refiner> refiner = Refiner::Create(recording.skeleton, options);
  if (!refiner.ok()) return refiner.status();
  std::vector<RefinedFrame> out;
  out.reserve(recording.frames.size());
  for (size_t k = 0; k < recording.frames.size(); ++k) {
    if (absl::Status pushed = refiner->Push(k, recording.frames[k], out); !pushed.ok()) {
      return pushed;
    }
  }
  refiner->Flush(out);
  return out;
}

absl::StatusOr<OfflineMethod> ParseOfflineMethodName(const std::string& name) {
  if (name == "offline") return OfflineMethod::kOffline;
  if (name == "rts") return OfflineMethod::kRts;
  if (name == "butterworth") return OfflineMethod::kButterworth;
  return absl::InvalidArgumentError(absl::StrCat("unknown whole-recording method '", name,
                                                 "'; known: offline, rts, butterworth"));
}

bool IsOfflineMethodName(const std::string& name) { return ParseOfflineMethodName(name).ok(); }

absl::StatusOr<std::vector<RefinedFrame>> RefineOffline(const motion::Recording& recording,
                                                        const OfflineOptions& options) {
  switch (options.method) {
    case OfflineMethod::kOffline:
      return Offline(recording, options.streaming);
    case OfflineMethod::kRts: {
      filters::FilterBank::Options filter = options.streaming.filter;
      filter.method = filters::FilterMethod::kKalman;
      filter.model.nominal_rate_hz = options.streaming.nominal_rate_hz;
      absl::StatusOr<filters::FilterBank> bank =
          filters::FilterBank::Create(recording.skeleton.joint_count(), filter);
      if (!bank.ok()) return bank.status();
      absl::StatusOr<motion::Recording> smoothed = filters::RtsSmoothRecording(*bank, recording);
      if (!smoothed.ok()) return smoothed.status();
      return FromPositions(*smoothed, options.streaming);
    }
    case OfflineMethod::kButterworth: {
      absl::StatusOr<motion::Recording> smoothed =
          filters::ButterworthFiltFiltRecording(recording, options.butterworth);
      if (!smoothed.ok()) return smoothed.status();
      return FromPositions(*smoothed, options.streaming);
    }
  }
  return absl::InvalidArgumentError("unknown offline method");
}

motion::Recording ToRecording(const std::vector<RefinedFrame>& frames,
                              const motion::Recording& like) {
  motion::Recording out;
  out.skeleton = like.skeleton;
  out.nominal_rate_hz = like.nominal_rate_hz;
  out.source = like.source;
  out.frames.reserve(frames.size());
  for (const RefinedFrame& refined : frames) {
    motion::Frame frame;
    frame.capture_time_us = refined.capture_time_us;
    frame.positions_m = refined.positions_m;
    frame.confidence = Eigen::VectorXd::Ones(refined.positions_m.cols());
    out.frames.push_back(std::move(frame));
  }
  return out;
}

}  // namespace mocap::pipeline
