// Refiner::State: everything one session's Refiner holds, shared by the
// Refiner's implementation files (refiner.cc runs it, refiner_checkpoint.cc
// serialises it). Not part of the public API.
//
// Create builds the list of stages from the method's row of the MethodSpec
// table (method_spec.h); Push validates the frame and runs the stages in
// order, each on the pose the previous one left (State::estimate_m or
// held_m), then makes the result of the pose the last one chose:
//
//   raw             Hold
//   one_euro        OneEuro, Hold
//   kf, ekf, ukf,   Filter                      (+ Lag with lag_ms > 0)
//   tkf
//   tkf+de, _u-de,  Filter, Lengths*, Evolution
//   _g-de
//   default,        Filter, Lengths*, Projection  (with lag_ms > 0: Filter,
//   kf+projection                                  Lengths*, Lag(+projection))
//
// (* unless the lengths are given, kGiven). A stage holds what only it uses
// (its optimiser, smoother or filter objects); the session's mutable state
// (filter and lag states, the pose, covariances, DE carry-over, the lag
// ring) is in State, where the checkpoint reads it in a fixed order.
#ifndef MOCAP_CORE_PIPELINE_REFINER_STATE_H_
#define MOCAP_CORE_PIPELINE_REFINER_STATE_H_

#include <cstdint>
#include <optional>
#include <random>
#include <utility>
#include <variant>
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
#include "core/pipeline/method_spec.h"
#include "core/pipeline/refiner.h"

namespace mocap::pipeline {

// One Push through the stages: the input, its report, and the result to make
// (a lag stage replaces it with the frame it emits).
struct StagePass {
  uint64_t sequence = 0;
  const motion::Frame* frame = nullptr;
  FrameReport report;
  bool ready = true;                        // false: nothing to emit (the lag window fills)
  const motion::Positions* pose = nullptr;  // the result's pose
  uint64_t result_sequence = 0;
  int64_t result_time_us = 0;
  const FrameReport* result_report = nullptr;
  const std::vector<bool>* result_observed = nullptr;
};

// The stages. Run(state, pass) advances one frame; OK unless a component
// refuses the frame.
struct HoldStage {  // the held input is the pose, R its covariance
  absl::Status Run(Refiner::State& s, StagePass& pass);
};
struct OneEuroStage {  // One Euro per coordinate into the held input
  filters::OneEuroFilter filter;
  absl::Status Run(Refiner::State& s, StagePass& pass);
};
struct FilterStage {  // the filter bank's step; its output is the pose
  absl::Status Run(Refiner::State& s, StagePass& pass);
};
struct LengthStage {  // the online bone-length estimator (not with given lengths)
  absl::Status Run(Refiner::State& s, StagePass& pass);
};
struct EvolutionStage {  // DE on the pose (TKF+DE, TKF_U-DE, TKF_G-DE)
  BoneStage variant = BoneStage::kGaussianDe;
  optimise::DifferentialEvolution evolution;
  optimise::BoneObjective objective;
  absl::Status Run(Refiner::State& s, StagePass& pass);
};
struct ProjectionStage {  // causal projection onto the lengths, maybe fed back
  optimise::BoneProjection projection;
  bool feedback = false;
  absl::Status Run(Refiner::State& s, StagePass& pass);
};
struct LagStage {  // fixed-lag smoothing, then the projection if the method projects
  filters::FixedLagSmoother smoother;
  std::optional<optimise::BoneProjection> projection;
  absl::Status Run(Refiner::State& s, StagePass& pass);
};
using Stage = std::variant<HoldStage, OneEuroStage, FilterStage, LengthStage, EvolutionStage,
                           ProjectionStage, LagStage>;

struct Refiner::State {
  State(skeleton::Skeleton skeleton_in, Options options_in, Options resolved_in,
        const MethodSpec& spec_in, filters::FilterBank bank_in,
        optimise::BoneLengthEstimator estimator_in, angles::JointAngles angles_in)
      : skeleton(std::move(skeleton_in)),
        options(std::move(options_in)),
        resolved(std::move(resolved_in)),
        spec(&spec_in),
        bank(std::move(bank_in)),
        estimator(std::move(estimator_in)),
        angles(std::move(angles_in)) {}

  skeleton::Skeleton skeleton;
  Options options;  // as passed to Create (Refiner::options)
  // What the stages run with: `options` with the filter bank's method from
  // the spec, the nominal rate and (lagged) smoothing q resolved. The
  // checkpoint binding hashes these.
  Options resolved;
  const MethodSpec* spec;  // the method's row (never null)
  int lag_frames = 0;
  std::vector<Stage> stages;

  // Every method has these: the bank's rule for missing joints validates
  // every frame, the estimator holds the reference lengths, the angles make
  // every result.
  filters::FilterBank bank;
  filters::BankState bank_state;
  optimise::BoneLengthEstimator estimator;
  angles::JointAngles angles;
  filters::FixedLagState lag_state;                            // LagStage's window
  std::vector<filters::OneEuroFilter::State> one_euro_states;  // 3J, OneEuroStage's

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
    return estimator.lengths_m();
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

  // The lag stage (the last one) when lag_frames > 0, else nullptr.
  LagStage* lag_stage() { return stages.empty() ? nullptr : std::get_if<LagStage>(&stages.back()); }

  // The result of a pose: unknown joints placed (into output_m), every field filled.
  void Finish(const motion::Positions& positions_m, uint64_t sequence, int64_t time_us,
              const FrameReport& report, const std::vector<bool>& observed, RefinedFrame& out);
};

}  // namespace mocap::pipeline

#endif  // MOCAP_CORE_PIPELINE_REFINER_STATE_H_
