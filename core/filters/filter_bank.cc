#include "core/filters/filter_bank.h"

#include <cassert>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/filters/extended_kalman_filter.h"

namespace mocap::filters {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

}  // namespace

Eigen::Vector3d JointState::position_m() const {
  return Eigen::Vector3d(axes[0].x[0], axes[1].x[0], axes[2].x[0]);
}

Eigen::Vector3d JointState::velocity_mps() const {
  return Eigen::Vector3d(axes[0].x[1], axes[1].x[1], axes[2].x[1]);
}

Eigen::Matrix3d JointState::position_covariance_m2() const {
  // The axes are independent (§1.1), so the position block is diagonal.
  return Eigen::Vector3d(axes[0].P(0, 0), axes[1].P(0, 0), axes[2].P(0, 0)).asDiagonal();
}

absl::Status FilterBank::Options::Validate() const {
  if (absl::Status s = model.Validate(); !s.ok()) return s;
  if (absl::Status s = measurement_noise.Validate(); !s.ok()) return s;
  if (absl::Status s = unscented.Validate(); !s.ok()) return s;
  if (absl::Status s = tobit.Validate(); !s.ok()) return s;
  if (velocity_window_frames < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("velocity_window_frames must be ≥ 1, got ", velocity_window_frames));
  }
  if (!std::isfinite(band_margin_sigmas) || band_margin_sigmas < 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("band_margin_sigmas must be finite and ≥ 0, got ", band_margin_sigmas));
  }
  if (reinitialise_after_coasting_frames < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("reinitialise_after_coasting_frames must be ≥ 1, got ",
                     reinitialise_after_coasting_frames));
  }
  if (!(missing_confidence_threshold >= 0.0 && missing_confidence_threshold < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "missing_confidence_threshold must be in [0, 1), got ", missing_confidence_threshold));
  }
  if (!(missing_velocity_decay_s >= 0.0) || !std::isfinite(missing_velocity_decay_s)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "missing_velocity_decay_s must be finite and >= 0, got ", missing_velocity_decay_s));
  }
  if (absl::Status s = adaptive_noise.Validate(); !s.ok()) return s;
  if (!(max_abs_coordinate_m > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_abs_coordinate_m must be > 0, got ", max_abs_coordinate_m));
  }
  return absl::OkStatus();
}

absl::StatusOr<FilterBank> FilterBank::Create(int joint_count, const Options& options) {
  if (joint_count < 1) {
    return absl::InvalidArgumentError(absl::StrCat("joint_count must be ≥ 1, got ", joint_count));
  }
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  absl::StatusOr<UnscentedKalmanFilter> unscented =
      UnscentedKalmanFilter::Create(options.unscented);
  if (!unscented.ok()) return unscented.status();
  absl::StatusOr<TobitKalmanFilter> tobit = TobitKalmanFilter::Create(options.tobit);
  if (!tobit.ok()) return tobit.status();
  return FilterBank(joint_count, options, *unscented, *tobit);
}

FilterBank::FilterBank(int joint_count, const Options& options,
                       const UnscentedKalmanFilter& unscented, const TobitKalmanFilter& tobit)
    : joint_count_(joint_count),
      options_(options),
      model_(options.model),
      unscented_(unscented),
      tobit_(tobit) {}

BankState FilterBank::InitialState() const {
  BankState state;
  state.joints.resize(joint_count_);
  for (JointState& joint : state.joints) {
    const double start = options_.adaptive_noise.start_sigma_m;
    joint.noise = InitialNoiseEstimate(start > 0.0 ? Eigen::Vector3d::Constant(start * start)
                                                   : options_.measurement_noise.variances_m2);
  }
  state.velocity_window_mps.assign(
      static_cast<size_t>(joint_count_) * options_.velocity_window_frames, Eigen::Vector3d::Zero());
  return state;
}

bool FilterBank::IsMissing(const motion::Frame& frame, int joint) const {
  if (frame.confidence.size() > 0 &&
      !(frame.confidence[joint] > options_.missing_confidence_threshold)) {
    return true;
  }
  for (int i = 0; i < 3; ++i) {
    const double c = frame.positions_m(i, joint);
    if (!std::isfinite(c) || std::abs(c) > options_.max_abs_coordinate_m) return true;
  }
  return false;
}

void FilterBank::InitializeJoint(const Eigen::Vector3d& measurement_m, JointState& joint,
                                 Eigen::Vector3d* window) const {
  // p0 = the measurement, v0 = 0, P0 = diag(σ², σ_v²) per axis (algorithms.md §1.5 item 5).
  for (int i = 0; i < 3; ++i) {
    joint.axes[i].x = Eigen::Vector2d(measurement_m[i], 0.0);
    joint.axes[i].P = model_.InitialCovariance(options_.adaptive_noise.measurement
                                                   ? joint.noise.variance_m2[i]
                                                   : options_.measurement_noise.variances_m2[i]);
  }
  joint.initialized = true;
  joint.restarted = true;
  joint.band_lower_m.setConstant(-kInfinity);
  joint.band_upper_m.setConstant(kInfinity);
  // A new track: the band stays infinite until the window refills.
  joint.velocity_window_count = 0;
  joint.velocity_window_next = 0;
  joint.consecutive_coasting_frames = 0;
  PushVelocity(joint, window);
}

void FilterBank::PushVelocity(JointState& joint, Eigen::Vector3d* window) const {
  const int capacity = options_.velocity_window_frames;
  window[joint.velocity_window_next] = joint.velocity_mps();
  joint.velocity_window_next = (joint.velocity_window_next + 1) % capacity;
  if (joint.velocity_window_count < capacity) ++joint.velocity_window_count;
}

double MissingVelocityDecay(const FilterBank::Options& options, double dt_s) {
  return options.missing_velocity_decay_s > 0.0 ? std::exp(-dt_s / options.missing_velocity_decay_s)
                                                : 1.0;
}

absl::Status FilterBank::Step(const motion::Frame& frame, BankState& state) const {
  if (frame.positions_m.cols() != joint_count_) {
    return absl::InvalidArgumentError(absl::StrCat("frame has ", frame.positions_m.cols(),
                                                   " joints, the bank filters ", joint_count_));
  }
  if (frame.confidence.size() != 0 && frame.confidence.size() != joint_count_) {
    return absl::InvalidArgumentError(absl::StrCat("frame has ", frame.confidence.size(),
                                                   " confidences for ", joint_count_, " joints"));
  }
  const int capacity = options_.velocity_window_frames;
  if (static_cast<int>(state.joints.size()) != joint_count_ ||
      state.velocity_window_mps.size() != static_cast<size_t>(joint_count_) * capacity) {
    return absl::FailedPreconditionError(
        "bank state does not match the bank (joint count or velocity window)");
  }

  // Δt from capture timestamps; the nominal rate only as fallback.
  const double dt_s = model_.StepSeconds(state.has_previous_frame, state.previous_capture_time_us,
                                         frame.capture_time_us);
  const Eigen::Matrix2d F = model_.Transition(dt_s);    // (3)
  const Eigen::Matrix2d Q = model_.ProcessNoise(dt_s);  // (1)
  const bool adaptive = options_.adaptive_noise.measurement;
  const Eigen::Vector3d& shared_variances = options_.measurement_noise.variances_m2;
  const Eigen::Vector3d shared_sigmas = shared_variances.cwiseSqrt();
  const FilterMethod method = options_.method;
  const double decay = MissingVelocityDecay(options_, dt_s);

  for (int j = 0; j < joint_count_; ++j) {
    JointState& joint = state.joints[j];
    Eigen::Vector3d* window = &state.velocity_window_mps[static_cast<size_t>(j) * capacity];
    joint.restarted = false;
    const bool missing = IsMissing(frame, j);
    const Eigen::Vector3d measurement = frame.positions_m.col(j);
    // This frame's R is the estimate before its measurement is seen.
    const Eigen::Vector3d variances = adaptive ? joint.noise.variance_m2 : shared_variances;
    const Eigen::Vector3d sigmas = adaptive ? variances.cwiseSqrt() : shared_sigmas;
    if (adaptive) ObserveNoise(options_.adaptive_noise, measurement, dt_s, !missing, joint.noise);
    if (!joint.initialized) {
      if (missing) {
        ++joint.counters.missing;
      } else {
        InitializeJoint(measurement, joint, window);
      }
      continue;
    }

    // (7)–(8) The band, centred on the previous filtered position, half-width
    // |v_max|·Δt + κσ per axis; infinite for the KF and until the window is full.
    const bool banded = method != FilterMethod::kKalman && joint.velocity_window_count == capacity;
    for (int i = 0; i < 3; ++i) {
      if (!banded) {
        joint.band_lower_m[i] = -kInfinity;
        joint.band_upper_m[i] = kInfinity;
        continue;
      }
      double max_abs_velocity = 0.0;
      for (int n = 0; n < joint.velocity_window_count; ++n) {
        max_abs_velocity = std::max(max_abs_velocity, std::abs(window[n][i]));
      }
      const double half_width = max_abs_velocity * dt_s + options_.band_margin_sigmas * sigmas[i];
      const double previous = joint.axes[i].x[0];
      joint.band_lower_m[i] = previous - half_width;  // (8) TL = p_{k−1} − |v_max| Δt (− κσ)
      joint.band_upper_m[i] = previous + half_width;  // (7) TH = p_{k−1} + |v_max| Δt (+ κσ)
    }

    if (missing) {  // predict only
      for (int i = 0; i < 3; ++i) {
        joint.axes[i] = method == FilterMethod::kUnscented ? unscented_.Predict(joint.axes[i], F, Q)
                                                           : PredictAxis(joint.axes[i], F, Q);
        if (decay < 1.0) {  // x ← D x, P ← D P D with D = diag(1, d)
          joint.axes[i].x[1] *= decay;
          joint.axes[i].P(0, 1) *= decay;
          joint.axes[i].P(1, 0) *= decay;
          joint.axes[i].P(1, 1) *= decay * decay;
        }
      }
      ++joint.counters.missing;
      PushVelocity(joint, window);
      continue;
    }

    bool any_clipped = false;
    bool any_coasted = false;
    for (int i = 0; i < 3; ++i) {
      const AxisBand band{joint.band_lower_m[i], joint.band_upper_m[i]};
      AxisUpdate update;
      switch (method) {
        case FilterMethod::kKalman:
          update = KalmanUpdateAxis(PredictAxis(joint.axes[i], F, Q), measurement[i], variances[i]);
          break;
        case FilterMethod::kExtended:
          update = ExtendedUpdateAxis(PredictAxis(joint.axes[i], F, Q), measurement[i],
                                      variances[i], band);
          break;
        case FilterMethod::kUnscented:
          update = unscented_.Update(unscented_.Predict(joint.axes[i], F, Q), measurement[i],
                                     variances[i], band);
          break;
        case FilterMethod::kTobit:
          update =
              tobit_.Update(PredictAxis(joint.axes[i], F, Q), measurement[i], variances[i], band);
          break;
      }
      joint.axes[i] = update.state;
      any_clipped = any_clipped || update.clipped;
      any_coasted = any_coasted || update.coasted;
    }
    if (any_clipped) ++joint.counters.censored;
    if (any_coasted) {
      ++joint.counters.coasting;
      if (++joint.consecutive_coasting_frames >= options_.reinitialise_after_coasting_frames) {
        // The track is lost: restart it at the measurement (§1.5 item 4).
        InitializeJoint(measurement, joint, window);
        ++joint.counters.reinitialised;
        continue;
      }
    } else {
      joint.consecutive_coasting_frames = 0;
    }
    PushVelocity(joint, window);
  }

  state.has_previous_frame = true;
  state.previous_capture_time_us = frame.capture_time_us;
  ++state.frame_count;
  state.last_dt_s = dt_s;
  state.last_transition = F;
  state.last_process_noise = Q;
  return absl::OkStatus();
}

absl::Status FilterBank::SetPositions(const motion::Positions& positions_m,
                                      BankState& state) const {
  if (positions_m.cols() != joint_count_ || static_cast<int>(state.joints.size()) != joint_count_) {
    return absl::InvalidArgumentError(absl::StrCat("SetPositions got ", positions_m.cols(),
                                                   " joints for a bank of ", joint_count_));
  }
  for (int j = 0; j < joint_count_; ++j) {
    JointState& joint = state.joints[j];
    if (!joint.initialized || !positions_m.col(j).allFinite()) continue;
    for (int i = 0; i < 3; ++i) joint.axes[i].x[0] = positions_m(i, j);
  }
  return absl::OkStatus();
}

motion::Positions FilteredPositions(const BankState& state) {
  motion::Positions positions(3, static_cast<Eigen::Index>(state.joints.size()));
  for (size_t j = 0; j < state.joints.size(); ++j) {
    positions.col(j) = state.joints[j].initialized
                           ? state.joints[j].position_m()
                           : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  return positions;
}

JointCounters TotalCounters(const BankState& state) {
  JointCounters total;
  for (const JointState& joint : state.joints) {
    total.missing += joint.counters.missing;
    total.coasting += joint.counters.coasting;
    total.reinitialised += joint.counters.reinitialised;
    total.censored += joint.counters.censored;
  }
  return total;
}

}  // namespace mocap::filters
