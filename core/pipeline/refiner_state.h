// Refiner::State: everything one session's Refiner holds, shared by the
// Refiner's implementation files (refiner.cc runs it, refiner_checkpoint.cc
// serialises it). Not part of the public API.
#ifndef MOCAP_CORE_PIPELINE_REFINER_STATE_H_
#define MOCAP_CORE_PIPELINE_REFINER_STATE_H_

#include <cstdint>
#include <optional>
#include <random>
#include <vector>

#include "core/angles/joint_angles.h"
#include "core/filters/filter_bank.h"
#include "core/filters/fixed_lag_smoother.h"
#include "core/filters/one_euro_filter.h"
#include "core/optimise/bone_length_estimator.h"
#include "core/optimise/bone_objective.h"
#include "core/optimise/bone_projection.h"
#include "core/optimise/differential_evolution.h"
#include "core/pipeline/joint_placement.h"
#include "core/pipeline/refiner.h"

namespace mocap::pipeline {

struct Refiner::State {
  skeleton::Skeleton skeleton;
  Options options;
  int lag_frames = 0;

  std::optional<filters::FilterBank> bank;
  filters::BankState bank_state;
  std::optional<filters::FixedLagSmoother> smoother;
  filters::FixedLagState lag_state;
  std::optional<optimise::BoneLengthEstimator> estimator;
  std::optional<optimise::BoneProjection> projection;
  std::optional<optimise::DifferentialEvolution> evolution;
  std::optional<optimise::BoneObjective> objective;
  std::optional<angles::JointAngles> angles;
  std::optional<filters::OneEuroFilter> one_euro;
  std::vector<filters::OneEuroFilter::State> one_euro_states;  // 3J

  std::mt19937_64 rng;
  Eigen::VectorXd given_lengths_m;
  motion::Positions held_m;      // last valid input per joint (raw, One Euro)
  motion::Positions estimate_m;  // the stage's working pose
  motion::Positions masked_m;    // input with missing joints as NaN (bone estimator)
  std::vector<Eigen::Matrix3d> covariances_m2;
  std::vector<Eigen::Matrix3d> measurement_covariances_m2;  // R per joint
  // DE carried across frames: the last best pose and the χ it was found at.
  bool has_previous_best = false;
  Eigen::VectorXd previous_best;
  motion::Positions previous_anchor_m;
  Eigen::VectorXd lower_, upper_;  // TKF_U-DE box, 3J

  // Lag ring: per frame slot, the sequence and report of the input frame.
  std::vector<uint64_t> ring_sequence;
  std::vector<FrameReport> ring_report;
  Eigen::MatrixXd ring_observed;  // J × slots: 1 where the joint was measured

  // Joints not known to the filter (never observed yet) placed from the
  // skeleton, and this frame's measured joints.
  JointPlacement placement;
  motion::Positions output_m;  // the pose a result is made of (placed copy)
  std::vector<bool> observed;  // J, this frame
  int64_t frames_pushed = 0;

  int joint_count() const { return skeleton.joint_count(); }

  // Reference bone lengths now known (NaN = not yet).
  const Eigen::VectorXd& ReferenceLengths() const {
    if (options.bone_lengths == BoneLengthSource::kGiven) return given_lengths_m;
    return estimator->lengths_m();
  }

  // P_j of every joint; a joint the filter has not seen yet is placed from
  // the skeleton and gets σ = kPlacedJointSigmaM per axis.
  void CollectCovariances() {
    for (int j = 0; j < joint_count(); ++j) {
      covariances_m2[j] =
          bank_state.joints[j].initialized
              ? bank_state.joints[j].position_covariance_m2()
              : Eigen::Matrix3d::Identity() * (kPlacedJointSigmaM * kPlacedJointSigmaM);
    }
  }

  // The measured joints of the frame in lag slot `slot` (into `observed`).
  const std::vector<bool>& RingObserved(int slot) {
    for (int j = 0; j < joint_count(); ++j) observed[j] = ring_observed(j, slot) != 0.0;
    return observed;
  }

  void RunEvolution(const motion::Frame& frame, FrameReport& report);
  // The result of a pose: unknown joints placed (into output_m), every field filled.
  void Finish(const motion::Positions& positions_m, uint64_t sequence, int64_t time_us,
              const FrameReport& report, const std::vector<bool>& observed, RefinedFrame& out);
};

}  // namespace mocap::pipeline

#endif  // MOCAP_CORE_PIPELINE_REFINER_STATE_H_
