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
#include "core/pipeline/joint_placement.h"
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

// Which joints each input frame measured (the rule of the filter bank).
std::vector<bool> ObservedJoints(const filters::FilterBank& bank, const motion::Frame& frame) {
  std::vector<bool> observed(frame.joint_count());
  for (int j = 0; j < frame.joint_count(); ++j) observed[j] = !bank.IsMissing(frame, j);
  return observed;
}

// Results of a peer smoother: positions only, a constant σ; joints it never
// saw placed from the skeleton (at their parents: no bone lengths are known).
absl::StatusOr<std::vector<RefinedFrame>> FromPositions(const motion::Recording& input,
                                                        const motion::Recording& smoothed,
                                                        const Options& options) {
  absl::StatusOr<angles::JointAngles> joint_angles =
      angles::JointAngles::Create(smoothed.skeleton, options.angles);
  if (!joint_angles.ok()) return joint_angles.status();
  absl::StatusOr<filters::FilterBank> bank =
      filters::FilterBank::Create(input.skeleton.joint_count(), options.filter);
  if (!bank.ok()) return bank.status();
  const int J = smoothed.skeleton.joint_count();
  const std::vector<Eigen::Matrix3d> covariances(
      J, Eigen::Matrix3d::Identity() * options.filter.measurement_noise.variances_m2.mean());
  const Eigen::VectorXd unknown = Eigen::VectorXd::Constant(smoothed.skeleton.bone_count(), kNaN);
  JointPlacement placement(smoothed.skeleton);
  std::vector<RefinedFrame> out(smoothed.frames.size());
  for (size_t k = 0; k < smoothed.frames.size(); ++k) {
    out[k].sequence = k;
    out[k].capture_time_us = smoothed.frames[k].capture_time_us;
    motion::Positions pose = smoothed.frames[k].positions_m;
    std::vector<Eigen::Matrix3d> frame_covariances = covariances;
    for (int j = 0; j < J; ++j) {
      if (!pose.col(j).allFinite()) {
        frame_covariances[j] =
            Eigen::Matrix3d::Identity() * kPlacedJointSigmaM * kPlacedJointSigmaM;
      }
    }
    placement.Place(unknown, pose);
    FillRefinedFrame(smoothed.skeleton, *joint_angles, pose, frame_covariances, unknown, out[k]);
    out[k].joint_observed = ObservedJoints(*bank, input.frames[k]);
  }
  return out;
}

// One frame of the forward pass as the backward pass needs it: per frame the
// shared F and Q, per joint axis x_{k|k}, P_{k|k} and whether it restarted.
struct ForwardHistory {
  int axes = 0;
  std::vector<Eigen::Matrix2d> transition, process_noise;  // per frame
  std::vector<filters::AxisState> filtered;                // frame-major, K × axes
  std::vector<char> restart, initialized;                  // K × axes, K × J

  void Record(const filters::BankState& state) {
    transition.push_back(state.last_transition);
    process_noise.push_back(state.last_process_noise);
    for (const filters::JointState& joint : state.joints) {
      initialized.push_back(joint.initialized);
      for (int i = 0; i < 3; ++i) {
        filtered.push_back(joint.axes[i]);
        restart.push_back(joint.restarted || !joint.initialized);
      }
    }
  }
};

// Ours: the Refiner's own forward pass (the `default` filter, its bone-length
// rule and projection, no feedback unless asked), recorded frame by frame;
// the exact RTS smoother per joint axis over it, which bridges the frames a
// joint was missing; every smoothed pose projected onto the bone lengths
// the forward pass's estimator holds after the last frame (it has seen the
// whole recording; the medians of the smoothed poses were 2× further from
// the truth on the tuning clips, docs/methods.md), or the raw medians
// (kFromRaw), weighted by the smoothed covariances.
absl::StatusOr<std::vector<RefinedFrame>> Offline(const motion::Recording& recording,
                                                  const Options& streaming) {
  const skeleton::Skeleton& skeleton = recording.skeleton;
  const int J = skeleton.joint_count();
  const size_t K = recording.frames.size();
  Options options = streaming;
  options.method = Method::kDefault;
  options.lag_ms = 0;
  if (options.smoothing_process_noise > 0.0) {
    options.filter.model.process_noise = options.smoothing_process_noise;
  }
  absl::StatusOr<Refiner> refiner = Refiner::Create(skeleton, options);
  if (!refiner.ok()) return refiner.status();
  absl::StatusOr<optimise::BoneProjection> projection =
      optimise::BoneProjection::Create(skeleton, options.projection);
  if (!projection.ok()) return projection.status();
  absl::StatusOr<angles::JointAngles> joint_angles =
      angles::JointAngles::Create(skeleton, options.angles);
  if (!joint_angles.ok()) return joint_angles.status();

  // Forward pass.
  ForwardHistory history;
  history.axes = 3 * J;
  history.filtered.reserve(K * 3 * J);
  history.restart.reserve(K * 3 * J);
  history.initialized.reserve(K * J);
  std::vector<std::vector<bool>> observed(K);
  std::vector<motion::Positions> raw_poses;
  RefinedFrame forward;
  for (size_t k = 0; k < K; ++k) {
    absl::StatusOr<bool> pushed = refiner->Push(k, recording.frames[k], forward);
    if (!pushed.ok()) return pushed.status();
    history.Record(*refiner->filter_state());
    observed[k] = forward.joint_observed;
    if (options.bone_lengths == BoneLengthSource::kFromRaw) {
      motion::Positions masked = recording.frames[k].positions_m;
      for (int j = 0; j < J; ++j) {
        if (!observed[k][j]) masked.col(j).setConstant(kNaN);
      }
      raw_poses.push_back(std::move(masked));
    }
  }

  // Backward pass: the exact RTS smoother per joint axis.
  std::vector<motion::Positions> poses(K, motion::Positions::Constant(3, J, kNaN));
  std::vector<std::vector<Eigen::Matrix3d>> pose_covariances(
      K, std::vector<Eigen::Matrix3d>(
             J, Eigen::Matrix3d::Identity() * kPlacedJointSigmaM * kPlacedJointSigmaM));
  std::vector<filters::AxisFilterStep> axis(K);
  for (int a = 0; a < 3 * J; ++a) {
    const int j = a / 3, i = a % 3;
    for (size_t k = 0; k < K; ++k) {
      axis[k].filtered = history.filtered[k * 3 * J + a];
      axis[k].transition = history.transition[k];
      axis[k].process_noise = history.process_noise[k];
      axis[k].restart = history.restart[k * 3 * J + a];
      if (!observed[k][j]) {
        // A predict-only step decayed the velocity: F' = D F, Q' = D Q D (filter_bank.h).
        const double d = filters::MissingVelocityDecay(options.filter, history.transition[k](0, 1));
        const Eigen::Matrix2d D = Eigen::Vector2d(1.0, d).asDiagonal();
        axis[k].transition = D * axis[k].transition;
        axis[k].process_noise = D * axis[k].process_noise * D;
      }
    }
    const std::vector<filters::AxisState> smoothed = filters::RtsSmoothAxis(axis);
    for (size_t k = 0; k < K; ++k) {
      if (!history.initialized[k * J + j]) continue;
      if (i == 0) pose_covariances[k][j].setZero();
      poses[k](i, j) = smoothed[k].x[0];
      pose_covariances[k][j](i, i) = smoothed[k].P(0, 0);
    }
  }

  // Bone lengths from the whole recording, then every pose projected and
  // the joints never seen placed.
  const Eigen::VectorXd reference =
      options.bone_lengths == BoneLengthSource::kGiven
          ? Eigen::Map<const Eigen::VectorXd>(options.reference_bone_lengths_m.data(),
                                              skeleton.bone_count())
                .eval()
      : options.bone_lengths == BoneLengthSource::kFromRaw ? MedianBoneLengths(skeleton, raw_poses)
                                                           : refiner->reference_lengths_m();
  JointPlacement placement(skeleton);
  std::vector<RefinedFrame> out(K);
  for (size_t k = 0; k < K; ++k) {
    if (reference.array().isFinite().any()) {
      projection->Project(poses[k], pose_covariances[k], reference, &poses[k]);
    }
    placement.Place(reference, poses[k]);
    out[k].sequence = k;
    out[k].capture_time_us = recording.frames[k].capture_time_us;
    FillRefinedFrame(skeleton, *joint_angles, poses[k], pose_covariances[k], reference, out[k]);
    out[k].joint_observed = std::move(observed[k]);
  }
  return out;
}

}  // namespace

Options DefaultOfflineStreamingOptions() {
  Options options = DefaultOptions({Method::kDefault, BoneLengthSource::kFromFilter});
  options.projection_feedback = false;
  options.filter.model.process_noise = 200.0;  // tuned as DefaultOptions says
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
      filter.missing_velocity_decay_s = 0.0;  // the peer as published: its RTS assumes one F
      filter.model.nominal_rate_hz = options.streaming.nominal_rate_hz;
      absl::StatusOr<filters::FilterBank> bank =
          filters::FilterBank::Create(recording.skeleton.joint_count(), filter);
      if (!bank.ok()) return bank.status();
      absl::StatusOr<motion::Recording> smoothed = filters::RtsSmoothRecording(*bank, recording);
      if (!smoothed.ok()) return smoothed.status();
      return FromPositions(recording, *smoothed, options.streaming);
    }
    case OfflineMethod::kButterworth: {
      absl::StatusOr<motion::Recording> smoothed =
          filters::ButterworthFiltFiltRecording(recording, options.butterworth);
      if (!smoothed.ok()) return smoothed.status();
      return FromPositions(recording, *smoothed, options.streaming);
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
    // Confidence 1 where the joint was measured in that frame, 0 where it was
    // predicted or placed (RefinedFrame::joint_observed; all 1 without it).
    frame.confidence = Eigen::VectorXd::Ones(refined.positions_m.cols());
    for (size_t j = 0; j < refined.joint_observed.size(); ++j) {
      if (!refined.joint_observed[j]) frame.confidence[static_cast<Eigen::Index>(j)] = 0.0;
    }
    out.frames.push_back(std::move(frame));
  }
  return out;
}

}  // namespace mocap::pipeline
