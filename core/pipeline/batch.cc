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
#include "core/pipeline/offline_smoother.h"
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

// Per-bone median over frames 0..count−1 of length(k, bone), leaving out
// the frames where it is not finite (a joint unknown or unobserved).
template <typename LengthOf>
Eigen::VectorXd MedianBoneLengths(const skeleton::Skeleton& skeleton, size_t count,
                                  const LengthOf& length_of) {
  Eigen::VectorXd lengths(skeleton.bone_count());
  std::vector<double> samples;
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    samples.clear();
    const skeleton::Bone& bone = skeleton.bones()[m];
    for (size_t k = 0; k < count; ++k) {
      const double length = length_of(k, bone);
      if (std::isfinite(length)) samples.push_back(length);
    }
    lengths[m] = Median(samples);
  }
  return lengths;
}

double BoneLength(const motion::Positions& pose, const skeleton::Bone& bone) {
  return (pose.col(bone.child) - pose.col(bone.parent)).norm();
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

// Ours: the Refiner's own forward pass (the `default` filter, its bone-length
// rule and projection, no feedback unless asked); the exact RTS smoother per
// joint axis over it, which bridges the frames a joint was missing; every
// smoothed pose projected onto the bone lengths the forward pass's estimator
// holds after the last frame (it has seen the whole recording; the medians of
// the smoothed poses were 2× further from the truth on the tuning clips,
// docs/methods.md), or the raw medians (kFromRaw), weighted by the smoothed
// covariances.
//
// The forward pass is not kept (OfflineSmoother re-runs it block by block),
// nor are the smoothed covariances: each block is projected as it comes.
absl::StatusOr<std::vector<RefinedFrame>> Offline(const motion::Recording& recording,
                                                  const Options& streaming) {
  const skeleton::Skeleton& skeleton = recording.skeleton;
  const int J = skeleton.joint_count();
  const size_t K = recording.frames.size();
  const Options forward = SmoothingOptions(streaming);
  absl::StatusOr<OfflineSmoother> smoother = OfflineSmoother::Create(recording, forward);
  if (!smoother.ok()) return smoother.status();
  const Options& options = smoother->options();
  absl::StatusOr<optimise::BoneProjection> projection =
      optimise::BoneProjection::Create(skeleton, options.projection);
  if (!projection.ok()) return projection.status();
  absl::StatusOr<angles::JointAngles> joint_angles =
      angles::JointAngles::Create(skeleton, options.angles);
  if (!joint_angles.ok()) return joint_angles.status();

  // Bone lengths from the whole recording.
  std::vector<RefinedFrame> out(K);
  Eigen::VectorXd reference;
  if (options.bone_lengths == BoneLengthSource::kGiven) {
    reference = Eigen::Map<const Eigen::VectorXd>(options.reference_bone_lengths_m.data(),
                                                  skeleton.bone_count());
  } else if (options.bone_lengths == BoneLengthSource::kFromRaw) {
    // The measured joints only.
    const filters::FilterBank& bank = smoother->bank();
    reference = MedianBoneLengths(skeleton, K, [&](size_t k, const skeleton::Bone& bone) {
      const motion::Frame& frame = recording.frames[k];
      return bank.IsMissing(frame, bone.parent) || bank.IsMissing(frame, bone.child)
                 ? kNaN
                 : BoneLength(frame.positions_m, bone);
    });
  } else {
    // The Refiner's own estimator over the whole forward pass.
    absl::StatusOr<Refiner> refiner = Refiner::Create(skeleton, options);
    if (!refiner.ok()) return refiner.status();
    RefinedFrame forward_frame;
    for (size_t k = 0; k < K; ++k) {
      absl::StatusOr<bool> pushed = refiner->Push(k, recording.frames[k], forward_frame);
      if (!pushed.ok()) return pushed.status();
    }
    reference = refiner->reference_lengths_m();
  }

  // Every smoothed pose projected and the joints never seen placed.
  JointPlacement placement(skeleton);
  const bool project = reference.array().isFinite().any();
  motion::Positions pose(3, J);
  std::vector<Eigen::Matrix3d> covariances(J);
  const absl::Status smoothed = smoother->Smooth(recording, [&](const SmoothedBlock& block) {
    for (size_t k = block.begin; k < block.end; ++k) {
      RefinedFrame& result = out[k];
      result.joint_observed.resize(J);
      for (int j = 0; j < J; ++j) {
        result.joint_observed[j] = block.is_observed(k, j);
        if (!block.is_initialized(k, j)) {
          pose.col(j).setConstant(kNaN);
          covariances[j] = Eigen::Matrix3d::Identity() * kPlacedJointSigmaM * kPlacedJointSigmaM;
          continue;
        }
        covariances[j].setZero();
        for (int i = 0; i < 3; ++i) {
          pose(i, j) = block.position_m(k, j, i);
          covariances[j](i, i) = block.variance_m2(k, j, i);
        }
      }
      if (project) projection->Project(pose, covariances, reference, &pose);
      placement.Place(reference, pose);
      result.sequence = k;
      result.capture_time_us = recording.frames[k].capture_time_us;
      FillRefinedFrame(skeleton, *joint_angles, pose, covariances, reference, result);
    }
  });
  if (!smoothed.ok()) return smoothed;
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

void ToFrame(const RefinedFrame& refined, motion::Frame& frame) {
  frame.capture_time_us = refined.capture_time_us;
  frame.positions_m = refined.positions_m;
  // Confidence 1 where the joint was measured in that frame, 0 where it was
  // predicted or placed (RefinedFrame::joint_observed; all 1 without it).
  frame.confidence.setOnes(refined.positions_m.cols());
  for (size_t j = 0; j < refined.joint_observed.size(); ++j) {
    if (!refined.joint_observed[j]) frame.confidence[static_cast<Eigen::Index>(j)] = 0.0;
  }
}

motion::Recording ToRecording(const std::vector<RefinedFrame>& frames,
                              const motion::Recording& like) {
  motion::Recording out;
  out.skeleton = like.skeleton;
  out.nominal_rate_hz = like.nominal_rate_hz;
  out.source = like.source;
  out.frames.resize(frames.size());
  for (size_t k = 0; k < frames.size(); ++k) ToFrame(frames[k], out.frames[k]);
  return out;
}

}  // namespace mocap::pipeline
