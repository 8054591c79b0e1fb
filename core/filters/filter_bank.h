// FilterBank: one constant-velocity filter per joint, run over whole
// motion::Frames — the kinematic half of TKF-DE (paper.md §3.1–3.2).
//
// Each joint is three independent per-axis [p, v] filters (exact decoupling,
// algorithms.md §1.1; the 6-state form is the test reference
// tests/core/filters/kalman_filter6.h). Per frame k, with Δt_k from the
// capture timestamps (the nominal rate only for the first frame or a
// Δt ≤ 0), every initialised joint is predicted (eq. 14–15) and, if its
// measurement is valid, updated by the chosen method:
//
//   kKalman     the linear KF (no band, no censoring)
//   kExtended   EKF with h(x) = clip(Hx, T_L, T_U)          (algorithms.md §2.1(a))
//   kUnscented  UKF, sigma points pushed through the clip    (§2.2)
//   kTobit      Tobit KF, eq. 13–17                          (§1.3)
//
// The band of the nonlinear methods (paper eq. 7–8, resolved as §1.5):
//
//   T_{L,U} = p̂_{k−1} ∓ (|v_max|·Δt_k + κσ),   per axis,
//   |v_max| = max |v̂| of the joint's last N filtered velocities (ring buffer),
//
// infinite (= plain KF) until the window holds N velocities. A measurement
// outside the band is clipped to it (the Tobit observation). An axis whose
// update carries no information coasts (TKF: p_U < min_uncensored_probability;
// EKF: prediction outside the band; UKF: all sigma points clipped to one
// side); after M consecutive frames with a coasting axis the joint is
// re-initialised at its measurement. A joint is missing for a frame when its
// confidence ≤ missing_confidence_threshold or a coordinate is NaN/Inf or
// larger than max_abs_coordinate_m: it is predicted only. Every one of these
// events is counted per joint (JointCounters).
//
// Pure filter: the bank is immutable; everything that changes lives in the
// plain copyable BankState (a checkpoint is a copy). BankState's vectors are
// sized once by InitialState() and never grow: Step allocates nothing.
//
//   absl::StatusOr<FilterBank> bank = FilterBank::Create(skeleton.joint_count(), {});
//   BankState state = bank->InitialState();
//   for (const motion::Frame& frame : take.frames) {
//     if (absl::Status s = bank->Step(frame, state); !s.ok()) return s;
//     Eigen::Vector3d p = state.joints[0].position_m();  // P_j: position_covariance_m2()
//   }
#ifndef MOCAP_CORE_FILTERS_FILTER_BANK_H_
#define MOCAP_CORE_FILTERS_FILTER_BANK_H_

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/field_visitor.h"
#include "core/filters/constant_velocity_model.h"
#include "core/filters/kalman_filter.h"
#include "core/filters/noise_estimator.h"
#include "core/filters/tobit_kalman_filter.h"
#include "core/filters/unscented_kalman_filter.h"
#include "core/motion/coordinate_limits.h"
#include "core/motion/motion.h"

namespace mocap::filters {

enum class FilterMethod {
  kKalman,     // linear KF, no censoring
  kExtended,   // EKF, censoring as the nonlinearity
  kUnscented,  // UKF, sigma points through the clip
  kTobit,      // Tobit KF (the paper's)
};

// Per-joint event counts since the joint's state was created.
struct JointCounters {
  int64_t missing = 0;        // frames predicted only: measurement invalid or absent
  int64_t coasting = 0;       // frames with at least one axis coasting
  int64_t reinitialised = 0;  // re-initialisations after M coasting frames
  int64_t censored = 0;       // frames with at least one axis clipped to the band
};

// The filter of one joint. Plain value; fixed-size members only.
struct JointState {
  bool initialized = false;       // has seen a valid measurement
  bool restarted = false;         // (re)initialised at the last Step: no link to the frame before
  std::array<AxisState, 3> axes;  // x, y, z: [p m, v m/s], 2×2 P
  Eigen::Vector3d band_lower_m =
      Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());  // T_L of the last Step
  Eigen::Vector3d band_upper_m =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());  // T_U of the last Step
  int velocity_window_count = 0;  // filled entries of this joint's ring buffer (≤ N)
  int velocity_window_next = 0;   // slot the next velocity goes to
  int consecutive_coasting_frames = 0;
  JointCounters counters;
  // R learned from this joint's data (Options::adaptive_noise.measurement);
  // starts at Options::measurement_noise, unused when off.
  NoiseEstimate noise;

  Eigen::Vector3d position_m() const;              // p̂ (meaningful when initialized)
  Eigen::Vector3d velocity_mps() const;            // v̂
  Eigen::Matrix3d position_covariance_m2() const;  // P_j: 3×3 position block (diagonal)
};

// Everything the bank changes, for all joints. Sized once by InitialState().
struct BankState {
  std::vector<JointState> joints;                    // J
  std::vector<Eigen::Vector3d> velocity_window_mps;  // J·N; joint j's ring is [j·N, (j+1)·N)
  bool has_previous_frame = false;
  int64_t previous_capture_time_us = 0;  // capture time of the last Step's frame
  int64_t frame_count = 0;               // Steps taken
  double last_dt_s = 0.0;                // Δt of the last Step
  Eigen::Matrix2d last_transition = Eigen::Matrix2d::Identity();  // per-axis F of the last Step
  Eigen::Matrix2d last_process_noise = Eigen::Matrix2d::Zero();   // per-axis Q of the last Step
};

class FilterBank final {
 public:
  // Copyable value type.
  struct Options {
    FilterMethod method = FilterMethod::kTobit;  // which filter runs per joint
    ConstantVelocityModel::Options model;        // q, its form, nominal rate, σ_v0
    // σ per axis of a joint measurement; 7 cm is the paper's AWGN (§4).
    MeasurementNoise measurement_noise = MeasurementNoise::FromSigma(0.07);
    // N: filtered velocities in the |v_max| window (paper: ~50 frames), frames ≥ 1.
    int velocity_window_frames = 50;
    // κ: band half-width floor in measurement σ (|v_max|Δt + κσ), ≥ 0.
    double band_margin_sigmas = 1.0;
    UnscentedKalmanFilter::Options unscented;  // α, β, κ of the UKF
    TobitKalmanFilter::Options tobit;          // p_U floor, z clamp
    // M: consecutive frames with a coasting axis before the joint is re-initialised, ≥ 1.
    int reinitialise_after_coasting_frames = 5;
    // A joint whose confidence is ≤ this is missing for that frame, in [0, 1).
    double missing_confidence_threshold = 0.0;
    // A coordinate beyond ±this (m) marks the joint missing (absurd value).
    double max_abs_coordinate_m = motion::kMaxAbsCoordinateM;
    // τ ≥ 0, seconds: while a joint is missing its velocity decays, each
    // predict-only step multiplying v̂ by d = exp(−Δt/τ) (F' = diag(1, d) F,
    // Q' = diag(1, d) Q diag(1, d)), so a joint lost for a second stops
    // instead of flying off along its last velocity. 0: constant velocity
    // through the gap (the paper's model, which says nothing of missing data).
    double missing_velocity_decay_s = 0.0;
    // measurement: each joint's R per axis learned from its data
    // (noise_estimator.h), starting at measurement_noise; the band's κσ
    // uses the joint's σ̂. Off: measurement_noise for every joint.
    AdaptiveNoiseOptions adaptive_noise;

    // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("method", method);
      v("model", model);
      v("measurement_noise", measurement_noise);
      v("velocity_window_frames", velocity_window_frames);
      v("band_margin_sigmas", band_margin_sigmas);
      v("unscented", unscented);
      v("tobit", tobit);
      v("reinitialise_after_coasting_frames", reinitialise_after_coasting_frames);
      v("missing_confidence_threshold", missing_confidence_threshold);
      v("max_abs_coordinate_m", max_abs_coordinate_m);
      v("missing_velocity_decay_s", missing_velocity_decay_s);
      // Bound after every other field of the session's options and only when
      // on (refiner_checkpoint.cc), so the bindings of sessions without it are
      // what they were before it.
      v("adaptive_noise", adaptive_noise, base::FieldRole::kUnbound);
    }

    absl::Status Validate() const;
  };

  // INVALID_ARGUMENT for joint_count < 1 or options that fail Validate().
  static absl::StatusOr<FilterBank> Create(int joint_count, const Options& options);

  int joint_count() const { return joint_count_; }
  const Options& options() const { return options_; }
  const ConstantVelocityModel& model() const { return model_; }

  // A state for this bank: no joint initialised, every vector at its final size.
  BankState InitialState() const;

  // Filters one frame. INVALID_ARGUMENT if the frame's joint count differs
  // or its confidence has neither 0 nor J entries (an empty confidence means
  // full confidence); FAILED_PRECONDITION if state was not made for this bank.
  // On error state is unchanged. Allocates nothing.
  absl::Status Step(const motion::Frame& frame, BankState& state) const;

  // Overwrites the filtered positions with an external correction (the
  // bone-length projection fed back): p̂_j ← positions_m.col(j) for every
  // initialised joint whose column is finite; v̂ and P are kept (a simple,
  // documented choice: the correction is treated as exact information about
  // the mean only). The next band centres on the corrected position.
  // INVALID_ARGUMENT on a size mismatch.
  absl::Status SetPositions(const motion::Positions& positions_m, BankState& state) const;

  // Whether a joint's measurement in this frame counts as missing.
  bool IsMissing(const motion::Frame& frame, int joint) const;

 private:
  FilterBank(int joint_count, const Options& options, const UnscentedKalmanFilter& unscented,
             const TobitKalmanFilter& tobit);

  void InitializeJoint(const Eigen::Vector3d& measurement_m, JointState& joint,
                       Eigen::Vector3d* window) const;
  void PushVelocity(JointState& joint, Eigen::Vector3d* window) const;

  int joint_count_;
  Options options_;
  ConstantVelocityModel model_;
  UnscentedKalmanFilter unscented_;
  TobitKalmanFilter tobit_;
};

// The filtered positions of all joints (3×J); NaN columns for joints not yet initialised.
motion::Positions FilteredPositions(const BankState& state);

// d of Options::missing_velocity_decay_s for a step of dt_s (1: no decay).
double MissingVelocityDecay(const FilterBank::Options& options, double dt_s);

// Sum of every joint's counters.
JointCounters TotalCounters(const BankState& state);

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_FILTER_BANK_H_
