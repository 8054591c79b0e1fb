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
// A whole-skeleton prior (E4) gives every bone a length from the first frame
// on. With r_m a bone's share of the body's summed bone length (a table of
// proportions; BuiltInBoneRatios), S_m = Σ_k s_m(k) and n_m the sample count,
//
//   (E4a) ŝ² = Σ_m S_m / Σ_m n_m r_m²        one overall scale from every bone at once
//   (E4b) Π_m = ŝ² r_m²                       the prior squared length
//   (E4c) L̄_m² = (S_m + ν_m Π_m) / (n_m + ν_m)
//
// is the posterior mean of L_m² when the prior has relative SD τ and a sample
// the variance of a squared length, 4L²v + 6v² (v = 2σ_s² per coordinate for
// two joints of error SD σ_s), counted c times for its correlation in time:
// ν_m = (c/τ²)(v/Π_m + 1.5 v²/Π_m²) samples, prior_weight = c/τ². Short bones,
// whose samples are mostly noise, lean on the prior; long ones leave it within
// a few dozen frames. With symmetry_weight > 0, a left bone and its right twin
// (the same name with "Left" and "Right" swapped) share a pair mean μ:
//
//   (E4d) w_m = n_m ν'_m / (n_m + ν'_m),  μ = (ν_p Π + Σ_pair w_m S_m/n_m) / (ν_p + Σ_pair w_m)
//   (E4e) L̄_m² = (S_m + ν'_m μ) / (n_m + ν'_m)
//
// ν'_m the same expression with symmetry_weight in place of prior_weight (the
// asymmetry's τ much smaller than the prior's) and ν_p the pair's prior weight
// (the mean of the two ν_m). Samples are gated (E3) once a bone has N of them.
//
// Noise biases lengths upwards: for joint estimates x_a + e_a, x_b + e_b with
// independent errors of covariances P_a, P_b, E‖x_a + e_a − x_b − e_b‖² =
// L² + tr(P_a + P_b). Add with covariances therefore uses the debiased squared
// length s = ‖x_a − x_b‖² − tr(P_a + P_b) (clamped at 0) in place of L²; the
// plain Add uses s = L².
//
// The range guard keeps every L̄_m inside what the bone's own samples support,
// whatever the covariances handed in claim. With u = ‖x_a − x_b‖² the raw
// (not debiased) squared length, m_u its mean and V_u its variance over the
// samples, a rigid bone under isotropic noise has m_u = L² + 3v and
// V_u = 4L²v + 6v² (v per coordinate, as above), so the data's own noise is
//
//   (E5) v̂ = (4 m_u − sqrt(16 m_u² − 24 V_u)) / 12     (v̂ = m_u / 3 when the root is complex)
//
// per bone. One bone's v̂ is unstable where noise dominates its length (the
// root is then nearly double), but the noise is the sensor's, the same for
// every joint: v̄ = the median of v̂ over the bones with N samples. Then
//
//   (E6) max(m_u − max(3 · 1.5 v̄, sqrt(V_u)) − e, floor² · m_u) ≤ L̄_m² ≤ m_u + 2 sqrt(V_u) + e,
//        e = 2 sqrt(V_u / n) (the sampling error of m_u over n samples)
//
// (a bone whose length really varies, as a depth sensor's foot does with the
// pose, has a wide V_u and so a wide range: its mean square is no floor for it)
// (floor = range_guard_floor): debiasing by a σ far above the sensor's (7 cm
// assumed, 1 cm real) can no longer shrink a bone to nothing, and a prior can
// not stretch one past its data. The window is a fixed-capacity buffer (N × M) sized in Create; Add
// allocates nothing and the whole state is a copyable value (a checkpoint).
//
//   absl::StatusOr<BoneLengthEstimator> lengths = BoneLengthEstimator::Create(skeleton, {}, 30.0);
//   for (const motion::Frame& frame : take.frames) lengths->Add(frame);
//   if (lengths->ready()) objective.SetReferenceLengths(lengths->lengths_m());
#ifndef MOCAP_CORE_OPTIMISE_BONE_LENGTH_ESTIMATOR_H_
#define MOCAP_CORE_OPTIMISE_BONE_LENGTH_ESTIMATOR_H_

#include <cstdint>
#include <utility>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/base/field_visitor.h"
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
    // (E4) The whole-skeleton prior, on skeletons with a table (BuiltInBoneRatios);
    // it replaces the calibration median and after_calibration by the gated running
    // mean shrunk towards the prior. c/τ² ≥ 0, samples per unit of the noise
    // ratio above; 0: no prior.
    double prior_weight = 0.0;
    // (E4d-e) ≥ 0, the same for left/right pooling (c/τ_sym²); 0: none.
    double symmetry_weight = 0.0;
    double prior_sample_sigma_m = 0.07;  // σ_s > 0, metres: a joint's per-coordinate error
    // (E5)-(E6) the range guard; range_guard_floor in [0, 1) is the smallest
    // L̄_m as a fraction of the raw RMS length.
    bool range_guard = true;
    double range_guard_floor = 0.1;

    // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("window_frames", window_frames);
      v("window_s", window_s);
      v("after_calibration", after_calibration);
      v("tracking_step_m", tracking_step_m);
      v("gate_m", gate_m);
      v("prior_weight", prior_weight);
      v("symmetry_weight", symmetry_weight);
      v("prior_sample_sigma_m", prior_sample_sigma_m);
      v("range_guard", range_guard);
      v("range_guard_floor", range_guard_floor);
    }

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
  // (E5) The moments of the range guard come from the raw input: the plain
  // Add and Add(frame) take theirs from the poses they are given (raw data);
  // the Add with covariances, fed filtered poses, takes none, and the caller
  // hands the raw input here (the filtered poses' lengths are smoothed, and
  // with the projection fed back pulled towards L̄, so they understate the
  // noise). A joint with a non-finite coordinate is missing.
  void ObserveRaw(const motion::Positions& positions_m);
  // (E6) the range the bone's raw samples support for L̄_m, metres: [lower,
  // upper], or NaN both while it has fewer than N samples.
  std::pair<double, double> SupportedRange(int bone) const;
  // (E5) v̂ of one bone, and the median over the bones with N samples (NaN: none yet).
  double BoneNoise(int bone) const;
  double PooledNoise() const;
  // Back to the state right after Create.
  void Reset();

  // (E4) The table of proportions r_m for a skeleton, in its bone order: the
  // mean share of each bone in the summed bone length of the CMU tuning
  // subjects 02, 07 and 16 (ASF skeletons of ../shared/data, as cmu21, each
  // subject once, left and right averaged). NaN for a bone the table does not
  // know (matched by bone name); empty when it knows none of them.
  static std::vector<double> BuiltInBoneRatios(const skeleton::Skeleton& skeleton);
  // Whether (E4) runs: a prior or symmetry weight and a table or twins.
  bool uses_prior() const { return uses_prior_; }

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
    Eigen::MatrixXd raw_moments;     // (E5) 3 × M: Σ u, Σ u², samples per bone
  };
  State ExportState() const;
  // INVALID_ARGUMENT (and nothing changes) when a shape differs from this
  // estimator's or a count is out of range.
  absl::Status ImportState(const State& state);

 private:
  BoneLengthEstimator(const skeleton::Skeleton& skeleton, const Options& options, int window);

  // One sample of bone m: its (debiased) squared length, m².
  void AddBone(int bone, double squared_m2);
  // (E5) one raw squared length of bone m into its moments.
  void AddRawMoments(int bone, double raw_squared_m2);
  // (E6) on every bone.
  void Guard();
  std::pair<double, double> SupportedRange(int bone, double pooled_v) const;
  // (E6) the pooled v̂ counts this many times: a joint's noise differs from
  // the median bone's, and an overestimate only widens the range.
  static constexpr double kGuardNoiseMargin = 1.5;
  // (E4) One sample of bone m in prior mode, then UpdatePrior once per frame.
  void AddPriorBone(int bone, double squared_m2);
  void UpdatePrior();
  // ν of (E4) for a prior squared length Π and a weight λ.
  double PriorSamples(double prior_m2, double weight) const;

  Options options_;
  int joint_count_ = 0;
  std::vector<int> parent_;                // per bone: joint a
  std::vector<int> child_;                 // per bone: joint b
  Eigen::MatrixXd window_m_;               // N × M, the calibration lengths
  std::vector<int> count_;                 // per bone: lengths in the window
  Eigen::VectorXd lengths_m_;              // L̄_m, NaN until calibrated
  Eigen::VectorXd sum_squared_m2_;         // (E3) Σ s over the samples taken
  std::vector<int64_t> sum_count_;         // (E3) n_m
  Eigen::MatrixXd raw_moments_;            // (E5) 3 × M: Σ u, Σ u², count
  mutable Eigen::VectorXd guard_scratch_;  // M, the pooled median's working copy
  Eigen::VectorXd scratch_;                // N, the median's working copy
  std::vector<char> present_;              // per joint, for the frame being added
  int calibrated_bones_ = 0;
  bool uses_prior_ = false;
  Eigen::VectorXd ratio_;  // (E4) r_m, NaN for bones without one
  std::vector<int> twin_;  // (E4d) the bone's left/right twin, −1 if none
};

}  // namespace mocap::optimise

#endif  // MOCAP_CORE_OPTIMISE_BONE_LENGTH_ESTIMATOR_H_
