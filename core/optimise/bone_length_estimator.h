// BoneLengthEstimator learns the reference bone lengths L̄_m of a live session
// from the poses themselves: DE_TKF feeds it the filter's output, DE_raw the
// raw input (design.md; algorithms.md §3.1 suggests the median).
//
// Per bone m, the first N frames in which both of its joints are present give
// N lengths L_m(k) = ‖x_a(k) − x_b(k)‖; then
//
//   (E1) L̄_m = median_k L_m(k)          (the mean of the two middle values for even N)
//
// which ignores up to half the window of outliers. Frames where a joint is
// missing (a non-finite position, or confidence 0 for a Frame) do not count
// for the bones at that joint. Until bone m has its N lengths, L̄_m is NaN and
// the bone is "not ready"; ready() is every bone calibrated. After that L̄_m
// is either frozen, or follows slow changes by the median-tracking step
//
//   (E2) L̄_m ← L̄_m + δ · sign(L_m(k) − L̄_m)      (δ = tracking_step_m per frame)
//
// whose fixed point is the running median, so single outliers move it by at
// most δ, or is the running mean of every gated sample since the start
//
//   (E3) L̄_m = sqrt( Σ_k s_m(k) / n_m ),  over frames with |sqrt(s_m(k)) − L̄_m| ≤ gate_m
//
// which keeps converging for as long as the session lasts.
//
// Noise biases lengths upwards: for joint estimates x_a + e_a, x_b + e_b with
// independent errors of covariances P_a, P_b, E‖x_a + e_a − x_b − e_b‖² =
// L² + tr(P_a + P_b). Add with covariances therefore uses the debiased squared
// length s = ‖x_a − x_b‖² − tr(P_a + P_b) (clamped at 0) in place of L²; the
// plain Add uses s = L². The window is a fixed-capacity buffer (N × M) sized in Create; Add
// allocates nothing and the whole state is a copyable value (a checkpoint).
//
//   absl::StatusOr<BoneLengthEstimator> lengths = BoneLengthEstimator::Create(skeleton, {}, 30.0);
//   for (const motion::Frame& frame : take.frames) lengths->Add(frame);
//   if (lengths->ready()) objective.SetReferenceLengths(lengths->lengths_m());
#ifndef MOCAP_CORE_OPTIMISE_BONE_LENGTH_ESTIMATOR_H_
#define MOCAP_CORE_OPTIMISE_BONE_LENGTH_ESTIMATOR_H_

#include <cstdint>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"

namespace mocap::optimise {

class BoneLengthEstimator final {
 public:
  enum class AfterCalibration {
    kFreeze,       // L̄_m stays the calibration median (E1)
    kTrackMedian,  // L̄_m moves by the median-tracking step (E2) every valid frame
    kRunningMean,  // L̄_m is the gated running mean (E3) of every sample since the start
  };

  struct Options {
    int window_frames = 30;  // N ≥ 1: valid lengths per bone in the median; used when window_s = 0
    // > 0: the window in seconds instead, N = ceil(window_s · rate_hz) with the
    // rate given to Create (1 s at 30 Hz is 30 frames).
    double window_s = 0.0;
    AfterCalibration after_calibration = AfterCalibration::kFreeze;
    double tracking_step_m = 1e-4;  // δ > 0, metres per frame for kTrackMedian (3 mm/s at 30 Hz)
    double gate_m = 0.1;            // > 0, metres: kRunningMean ignores samples this far from L̄_m

    // INVALID_ARGUMENT naming the first bad field.
    absl::Status Validate() const;
  };

  // Copyable and movable. INVALID_ARGUMENT on bad options, or when window_s > 0
  // and rate_hz is not > 0 (rate_hz is read only then).
  static absl::StatusOr<BoneLengthEstimator> Create(const skeleton::Skeleton& skeleton,
                                                    const Options& options, double rate_hz = 0.0);

  // One pose (3×J, metres); a joint with a non-finite coordinate is missing.
  void Add(const motion::Positions& positions_m);
  // The same, and a joint with confidence ≤ 0 is missing too (an empty
  // confidence vector means every joint is present).
  void Add(const motion::Frame& frame);
  // The same with each joint's error covariance (m², one per joint): the
  // samples are the debiased squared lengths above.
  // bias_scale multiplies the subtracted trace (1: the full debiasing; less
  // when the covariances overstate the errors).
  void Add(const motion::Positions& positions_m, absl::Span<const Eigen::Matrix3d> covariances_m2,
           double bias_scale = 1.0);
  // Back to the state right after Create.
  void Reset();

  int bone_count() const { return static_cast<int>(parent_.size()); }
  int window_frames() const { return static_cast<int>(window_m_.rows()); }
  // True once every bone has its N lengths.
  bool ready() const { return calibrated_bones_ == bone_count(); }
  bool bone_ready(int bone) const { return count_[bone] >= window_frames(); }
  // Lengths gathered for a bone so far (capped at N).
  int sample_count(int bone) const { return count_[bone]; }
  // L̄_m per bone in skeleton bone order, metres; NaN while not ready.
  const Eigen::VectorXd& lengths_m() const { return lengths_m_; }

  // Everything Add() has accumulated, for session checkpoints
  // (core/pipeline/refiner_checkpoint.cc). Import is the inverse of Export on
  // an estimator made with the same skeleton and options.
  struct State {
    Eigen::MatrixXd window_m;        // N × M calibration lengths, metres
    std::vector<int> count;          // per bone: lengths in the window, in [0, N]
    Eigen::VectorXd lengths_m;       // L̄_m, NaN until calibrated
    Eigen::VectorXd sum_squared_m2;  // (E3) Σ s per bone, m²
    std::vector<int64_t> sum_count;  // (E3) n_m per bone, ≥ 0
  };
  State ExportState() const;
  // INVALID_ARGUMENT (and nothing changes) when a shape differs from this
  // estimator's or a count is out of range.
  absl::Status ImportState(const State& state);

 private:
  BoneLengthEstimator(const skeleton::Skeleton& skeleton, const Options& options, int window);

  // One sample of bone m: its (debiased) squared length, m².
  void AddBone(int bone, double squared_m2);

  Options options_;
  int joint_count_ = 0;
  std::vector<int> parent_;         // per bone: joint a
  std::vector<int> child_;          // per bone: joint b
  Eigen::MatrixXd window_m_;        // N × M, the calibration lengths
  std::vector<int> count_;          // per bone: lengths in the window
  Eigen::VectorXd lengths_m_;       // L̄_m, NaN until calibrated
  Eigen::VectorXd sum_squared_m2_;  // (E3) Σ s over the samples taken
  std::vector<int64_t> sum_count_;  // (E3) n_m
  Eigen::VectorXd scratch_;         // N, the median's working copy
  std::vector<char> present_;       // per joint, for the frame being added
  int calibrated_bones_ = 0;
};

}  // namespace mocap::optimise

#endif  // MOCAP_CORE_OPTIMISE_BONE_LENGTH_ESTIMATOR_H_
