// Refiner: one capture session's pipeline, a frame in, a refined frame out.
//
//   raw frame -> validation (bad joints become "missing") -> per-joint filter bank
//             -> bone-length stage (DE of the paper, or our covariance-weighted
//                projection) -> optional fixed-lag smoothing -> joint angles
//
// The method decides which stages run: Create builds the list of stages from
// the method's row of the MethodSpec table (method_spec.h) and Push runs them
// in order. Every row of the paper's Tables 1-2 is a Method plus a
// BoneLengthSource, and the project's own methods are further Methods. A
// Refiner is a plain value: copying it copies the whole session state (that
// is what a checkpoint holds). It never reads a clock; the same frames,
// options and seed give bit-identical results.
//
//   absl::StatusOr<Refiner> refiner = Refiner::Create(*skeleton::BuiltIn("cmu21"), {});
//   std::vector<RefinedFrame> out;
//   refiner->Push(/*sequence=*/1, frame, out);   // appends 0 or 1 results (0 while a lag fills)
//   refiner->Flush(out);                         // end of stream: the lagged rest
//
// A stream that keeps one RefinedFrame and refills it allocates nothing per frame:
//   RefinedFrame result;
//   absl::StatusOr<bool> ready = refiner->Push(/*sequence=*/2, frame, result);
//   if (ready.ok() && *ready) Send(result);
#ifndef MOCAP_CORE_PIPELINE_REFINER_H_
#define MOCAP_CORE_PIPELINE_REFINER_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/angles/joint_angles.h"
#include "core/base/field_visitor.h"
#include "core/filters/filter_bank.h"
#include "core/filters/one_euro_filter.h"
#include "core/motion/motion.h"
#include "core/optimise/bone_length_estimator.h"
#include "core/optimise/bone_objective.h"
#include "core/optimise/bone_projection.h"
#include "core/optimise/differential_evolution.h"
#include "core/pipeline/method_spec.h"
#include "core/skeleton/skeleton.h"

namespace mocap::pipeline {

struct Options;
// The options a method runs with by default: the project's tuned values
// (docs/methods.md says where each comes from).
Options DefaultOptions(MethodChoice choice);

// The bounds Options::Validate enforces. The fixed-lag window holds
// round(lag_ms · nominal_rate_hz / 1000) frames, allocated at Create (about
// 3 KB each for cmu21), so both inputs and their product are bounded.
inline constexpr double kMaxNominalRateHz = 1000.0;  // nominal_rate_hz, Hz
inline constexpr int kMaxLagMs = 5000;               // lag_ms, ms
inline constexpr int kMaxLagFrames = 600;            // the window, frames (5 s at 120 Hz)

struct Options {
  Method method = Method::kDefault;
  BoneLengthSource bone_lengths = BoneLengthSource::kFromFilter;
  // kGiven: one length per skeleton bone, metres, in skeleton bone order.
  std::vector<double> reference_bone_lengths_m;
  uint64_t seed = 1;              // seeds every random draw of the session (DE)
  double nominal_rate_hz = 30.0;  // Δt fallback when capture times do not advance
  int lag_ms = 0;                 // fixed-lag smoothing window; 0 = causal, no delay

  // The stages' own options. DefaultOptions(choice) fills them with the
  // project's tuned values for a method. The Refiner runs the filter bank
  // with the method's filter (MethodSpec::filter) in place of filter.method,
  // and the nominal rate and smoothing q below: Refiner::filter_options().
  filters::FilterBank::Options filter;
  optimise::BoneLengthEstimator::Options bone_estimator;
  optimise::DifferentialEvolution::Options evolution;
  optimise::BoneProjection::Options projection;
  angles::JointAngles::Options angles;
  filters::OneEuroFilter::Options one_euro;
  // TKF+DE weighting ζ_j = clip(1 − |v̂_j|/speed, ζ_min, ζ_max) (algorithms.md
  // §3.6: a documented placeholder, the source's formula is unpublished).
  double plus_de_reference_speed_mps = 2.0;  // v_ref, m/s
  double plus_de_min_weight = 0.2;           // ζ_min in [0, 1]
  double plus_de_max_weight = 0.8;           // ζ_max in [ζ_min, 1]
  // TKF_U-DE before the band exists (first N frames): half-width of the box
  // in position standard deviations around χ_j.
  double uniform_box_sigmas = 3.0;
  // The DE rows' objective: the paper's S (eq. 23) with data_weight_m = 0, or
  // S' of algorithms.md §3.1 with its data term anchored at the filter's χ_j
  // and P_j when data_weight_m > 0 (beyond the paper; --params de_data_weight_m).
  optimise::BoneObjective::Options objective;
  // Our methods: after the projection, the projected position is fed back into
  // the filter state (the next prediction starts from it).
  bool projection_feedback = true;
  // Online bone lengths from debiased squared lengths (‖x_a − x_b‖² minus the
  // trace of both joints' error covariances; bone_length_estimator.h), which
  // removes the upward bias noise gives short bones.
  bool debias_bone_lengths = false;
  // The fraction of the covariance trace subtracted: the filter's P assumes
  // the measurement σ, which overstates the error of sensors whose noise is
  // mostly slow bias (the dmocap model), and the projection fed back makes the
  // estimates better than P says; `default` uses 0.7 (docs/methods.md).
  double bone_debias_fraction = 1.0;
  // The process noise q (m²/s⁴) of the filter when its output is smoothed:
  // with lag_ms > 0 the fixed-lag smoother's model, and `offline`'s. A
  // smoother sees the frames after the one it refines, so it can afford the
  // smoother model a causal filter cannot (it would lag); 0 = the filter's
  // own q (filter.model.process_noise). Sensor profiles set it.
  double smoothing_process_noise = 0.0;
  // Whether the measurement noise learned from the data
  // (filter.adaptive_noise.measurement) is kept when the output is smoothed
  // (lag_ms > 0, offline). Off: a smoother runs with filter.measurement_noise,
  // which on the UI-PRMD tuning trials smoothed better than the learned one
  // (a centimetre-class prior σ against the sensor's millimetre jitter:
  // docs/methods.md, "Noise from the data").
  bool smoothing_adaptive_noise = false;
  // The rate, Hz, at which the q above were tuned; > 0: Create multiplies the
  // filter's q by nominal_rate_hz / this. The piecewise white-acceleration q
  // (constant_velocity_model.h) is a variance per step, so the same q at a
  // higher rate diffuses the velocity less per second (q·Δt): a q tuned at
  // 30 Hz smooths a 120 Hz stream four times harder than it did at 30 Hz.
  // Scaling keeps q·Δt, the model's velocity diffusion per second. 0: q as
  // given. `default` uses 30 (its tuning rate); the paper's rows and the
  // peers keep their q.
  double process_noise_rate_hz = 0.0;
  // The filter `default` (and `offline`) runs; the paper's rows fix theirs.
  filters::FilterMethod default_filter = filters::FilterMethod::kTobit;

  // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
  template <class V>
  void VisitFields(V& v) {
    v("method", method);
    v("bone_lengths", bone_lengths);
    v("reference_bone_lengths_m", reference_bone_lengths_m);
    v("seed", seed);
    v("nominal_rate_hz", nominal_rate_hz);
    v("lag_ms", lag_ms);
    v("filter", filter);
    v("bone_estimator", bone_estimator);
    v("evolution", evolution);
    v("projection", projection);
    v("angles", angles);
    v("one_euro", one_euro);
    v("plus_de_reference_speed_mps", plus_de_reference_speed_mps);
    v("plus_de_min_weight", plus_de_min_weight);
    v("plus_de_max_weight", plus_de_max_weight);
    v("uniform_box_sigmas", uniform_box_sigmas);
    v("objective", objective);
    v("projection_feedback", projection_feedback);
    v("debias_bone_lengths", debias_bone_lengths);
    v("bone_debias_fraction", bone_debias_fraction);
    v("smoothing_process_noise", smoothing_process_noise);
    // Bound through the q it gives: the checkpoint binds the resolved options,
    // whose filter.model.process_noise is already scaled, so sessions that run
    // the same filter (at the tuning rate, with or without it) accept each
    // other's checkpoints.
    v("process_noise_rate_hz", process_noise_rate_hz, base::FieldRole::kUnbound);
    v("default_filter", default_filter);
    // Bound after every other field and only when on (refiner_checkpoint.cc),
    // so the bindings of sessions without it are what they were before it.
    v("smoothing_adaptive_noise", smoothing_adaptive_noise, base::FieldRole::kUnbound);
  }

  // INVALID_ARGUMENT naming the field that does not fit the skeleton or its range.
  absl::Status Validate(const skeleton::Skeleton& skeleton) const;
};

// What happened to one frame's input; counted, never fatal.
struct FrameReport {
  int missing_joints = 0;         // confidence 0, NaN/Inf or absurd: predicted only
  int coasting_joints = 0;        // TKF saw no usable measurement (p_U ≈ 0)
  int censored_axes = 0;          // measurement axes clipped to the TKF band
  int optimiser_generations = 0;  // DE generations, or projection iterations
  int optimiser_evaluations = 0;
  double bone_error_m = 0.0;  // mean |L_m − L̄_m| after refinement (0 until lengths are known)
};

struct RefinedFrame {
  uint64_t sequence = 0;             // the caller's tag of the input frame refined
  int64_t capture_time_us = 0;       // that frame's capture time
  motion::Positions positions_m;     // 3×J, metres
  Eigen::VectorXd position_sigma_m;  // J: sqrt(trace(P_j)/3), metres
  Eigen::VectorXd bone_lengths_m;    // per skeleton bone, metres
  Eigen::VectorXd angles_deg;        // per skeleton angle definition, degrees (NaN: undefined)
  // J: the joint was measured in this frame (confidence above the threshold,
  // finite, not absurd). An unobserved joint is predicted by its filter, or,
  // never seen yet, placed from the skeleton with σ = kPlacedJointSigmaM
  // (joint_placement.h): positions are never NaN.
  std::vector<bool> joint_observed;
  FrameReport report;
};

// The options of a filter whose output is smoothed (lag_ms > 0 and
// `offline`'s forward pass): smoothing_process_noise as the q when set, and
// the learned measurement noise off unless smoothing_adaptive_noise.
Options SmoothingOptions(const Options& options);

class Refiner final {
 public:
  // Copyable and movable: a copy is an independent session with the same state.
  Refiner(const Refiner&);
  Refiner& operator=(const Refiner&);
  Refiner(Refiner&&) noexcept;
  Refiner& operator=(Refiner&&) noexcept;
  ~Refiner();

  // INVALID_ARGUMENT when the options do not fit the skeleton.
  static absl::StatusOr<Refiner> Create(skeleton::Skeleton skeleton, Options options);

  // Refines one frame and appends the result(s) now ready to out: one per
  // frame without lag, none while the lag window fills. INVALID_ARGUMENT (and
  // nothing changes) when the frame's joint count differs from the skeleton's.
  absl::Status Push(uint64_t sequence, const motion::Frame& frame, std::vector<RefinedFrame>& out);

  // The same into a caller-owned result: true when `out` now holds the
  // refined frame, false while the lag window fills (out untouched). Every
  // field of `out` is overwritten, reusing its vectors' storage, so refilling
  // one RefinedFrame makes the steady state allocate nothing (for the methods
  // without DE; tests/core/pipeline/refiner_no_malloc_test.cc). Errors as above.
  absl::StatusOr<bool> Push(uint64_t sequence, const motion::Frame& frame, RefinedFrame& out);

  // End of stream: appends the frames still held by the lag window.
  void Flush(std::vector<RefinedFrame>& out);

  const skeleton::Skeleton& skeleton() const;
  // The options as passed to Create.
  const Options& options() const;
  // The filter bank's options as the Refiner runs it: options().filter with
  // the method's filter (MethodSpec::filter, or default_filter), the nominal
  // rate, and with lag_ms > 0 SmoothingOptions' q and R.
  const filters::FilterBank::Options& filter_options() const;
  // Frames pushed so far.
  int64_t frames_pushed() const;
  // Frames the lag window holds back (lag in frames; 0 without lag).
  int lag_frames() const;
  // The filter bank's state after the last Push (nullptr for the methods
  // without a filter: raw, one_euro): what a whole-recording smoother
  // records of the forward pass (batch.h, `offline`).
  const filters::BankState* filter_state() const;
  // The reference bone lengths L̄ the bone stage holds the pose to now, per
  // skeleton bone, metres (NaN: not known yet): what the bone-length
  // estimator has learned from every frame so far, or the given lengths.
  const Eigen::VectorXd& reference_lengths_m() const;

  // The whole session state as compact bytes (versioned, checksummed, bound
  // to the skeleton and options): what a checkpoint carries.
  std::string SerializeState() const;
  // A Refiner continuing exactly where the serialised one stopped.
  // INVALID_ARGUMENT for corrupted, foreign (other skeleton or options) or
  // too-new state, or options that Create would refuse.
  static absl::StatusOr<Refiner> Restore(skeleton::Skeleton skeleton, Options options,
                                         absl::string_view state);

  // The session state and the stages that run on it (refiner_state.h): not
  // part of the API, named here for the stages of refiner.cc.
  struct State;

 private:
  explicit Refiner(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace mocap::pipeline

#endif  // MOCAP_CORE_PIPELINE_REFINER_H_
