#include "core/pipeline/refiner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/base/check.h"
#include "core/filters/fixed_lag_smoother.h"
#include "core/optimise/bone_objective.h"
#include "core/pipeline/refined_frame.h"
#include "core/pipeline/refiner_state.h"

namespace mocap::pipeline {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

filters::FilterMethod FilterMethodOf(const Options& options) {
  switch (options.method) {
    case Method::kDefault:
      return options.default_filter;
    case Method::kKalman:
    case Method::kKalmanProjection:
      return filters::FilterMethod::kKalman;
    case Method::kExtendedKalman:
      return filters::FilterMethod::kExtended;
    case Method::kUnscentedKalman:
      return filters::FilterMethod::kUnscented;
    default:
      return filters::FilterMethod::kTobit;
  }
}

bool IsDe(Method method) {
  return method == Method::kTobitPlusDe || method == Method::kTobitUniformDe ||
         method == Method::kTobitGaussianDe;
}

bool Projects(Method method) {
  return method == Method::kDefault || method == Method::kKalmanProjection;
}

bool UsesBank(Method method) { return method != Method::kRaw && method != Method::kOneEuro; }

bool NeedsReference(Method method) { return IsDe(method) || Projects(method); }

int LagFrames(const Options& options) {
  if (options.lag_ms <= 0) return 0;
  return std::max(1,
                  static_cast<int>(std::lround(options.lag_ms * 1e-3 * options.nominal_rate_hz)));
}

// filters::FilteredPositions into an existing 3×J pose (no allocation):
// NaN for joints the filter has not seen yet.
void CopyFilteredPositions(const filters::BankState& state, motion::Positions& positions_m) {
  for (size_t j = 0; j < state.joints.size(); ++j) {
    positions_m.col(static_cast<Eigen::Index>(j)) = state.joints[j].initialized
                                                        ? state.joints[j].position_m()
                                                        : Eigen::Vector3d::Constant(kNaN);
  }
}

}  // namespace

void FillRefinedFrame(const skeleton::Skeleton& skeleton, const angles::JointAngles& angles,
                      const motion::Positions& positions_m,
                      const std::vector<Eigen::Matrix3d>& covariances_m2,
                      const Eigen::VectorXd& reference_m, RefinedFrame& out) {
  // Every field is resized (a no-op at the same size) and overwritten, so a
  // RefinedFrame reused frame after frame allocates nothing.
  const int J = skeleton.joint_count();
  out.positions_m = positions_m;
  out.position_sigma_m.resize(J);
  for (int j = 0; j < J; ++j) out.position_sigma_m[j] = std::sqrt(covariances_m2[j].trace() / 3.0);
  out.bone_lengths_m.resize(skeleton.bone_count());
  for (int m = 0; m < skeleton.bone_count(); ++m) {  // as motion::BoneLengths
    const skeleton::Bone& bone = skeleton.bones()[m];
    out.bone_lengths_m[m] = (positions_m.col(bone.child) - positions_m.col(bone.parent)).norm();
  }
  out.angles_deg.resize(angles.angle_count());
  angles.Compute(positions_m, out.angles_deg);
  double error = 0.0;
  int known = 0;
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    if (std::isfinite(reference_m[m]) && std::isfinite(out.bone_lengths_m[m])) {
      error += std::abs(out.bone_lengths_m[m] - reference_m[m]);
      ++known;
    }
  }
  out.report.bone_error_m = known > 0 ? error / known : 0.0;
}

absl::Status Options::Validate(const skeleton::Skeleton& skeleton) const {
  if (!(nominal_rate_hz > 0.0) || !(nominal_rate_hz <= kMaxNominalRateHz)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "nominal_rate_hz must be in (0, ", kMaxNominalRateHz, "] Hz, got ", nominal_rate_hz));
  }
  if (lag_ms < 0 || lag_ms > kMaxLagMs) {
    return absl::InvalidArgumentError(
        absl::StrCat("lag_ms must be in [0, ", kMaxLagMs, "], got ", lag_ms));
  }
  if (LagFrames(*this) > kMaxLagFrames) {
    return absl::InvalidArgumentError(
        absl::StrCat("lag_ms ", lag_ms, " at nominal_rate_hz ", nominal_rate_hz, " is ",
                     LagFrames(*this), " frames; the window holds at most ", kMaxLagFrames));
  }
  if (!(smoothing_process_noise >= 0.0) || !std::isfinite(smoothing_process_noise)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "smoothing_process_noise must be finite and >= 0, got ", smoothing_process_noise));
  }
  if (!(process_noise_rate_hz >= 0.0) || !(process_noise_rate_hz <= kMaxNominalRateHz)) {
    return absl::InvalidArgumentError(absl::StrCat("process_noise_rate_hz must be in [0, ",
                                                   kMaxNominalRateHz, "] Hz, got ",
                                                   process_noise_rate_hz));
  }
  if (lag_ms > 0 && !SupportsLag(method)) {
    return absl::InvalidArgumentError(absl::StrCat("method ", MethodName({method, bone_lengths}),
                                                   " does not support lag_ms > 0"));
  }
  if (bone_lengths == BoneLengthSource::kGiven && NeedsReference(method)) {
    if (static_cast<int>(reference_bone_lengths_m.size()) != skeleton.bone_count()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "reference_bone_lengths_m has ", reference_bone_lengths_m.size(), " lengths; skeleton '",
          skeleton.name(), "' has ", skeleton.bone_count(), " bones"));
    }
    for (size_t m = 0; m < reference_bone_lengths_m.size(); ++m) {
      const double length = reference_bone_lengths_m[m];
      if (!(length > 0.0) || !std::isfinite(length) || length > 10.0) {
        return absl::InvalidArgumentError(absl::StrCat("reference_bone_lengths_m[", m, "] (bone ",
                                                       skeleton.bones()[m].name,
                                                       ") must be in (0, 10] m, got ", length));
      }
    }
  }
  if (!(plus_de_reference_speed_mps > 0.0) || !(plus_de_min_weight >= 0.0) ||
      !(plus_de_max_weight <= 1.0) || !(plus_de_min_weight <= plus_de_max_weight)) {
    return absl::InvalidArgumentError(
        "TKF+DE weighting needs speed > 0 and 0 <= min weight <= max weight <= 1");
  }
  if (!(uniform_box_sigmas > 0.0)) {
    return absl::InvalidArgumentError("uniform_box_sigmas must be > 0");
  }
  for (const absl::Status& status :
       {filter.Validate(), bone_estimator.Validate(), evolution.Validate(), objective.Validate(),
        projection.Validate(), angles.Validate(), one_euro.Validate()}) {
    if (!status.ok()) return status;
  }
  return absl::OkStatus();
}

Refiner::Refiner(std::unique_ptr<State> state) : state_(std::move(state)) {}
Refiner::Refiner(const Refiner& other) : state_(std::make_unique<State>(*other.state_)) {}
Refiner& Refiner::operator=(const Refiner& other) {
  if (this != &other) state_ = std::make_unique<State>(*other.state_);
  return *this;
}
Refiner::Refiner(Refiner&&) noexcept = default;
Refiner& Refiner::operator=(Refiner&&) noexcept = default;
Refiner::~Refiner() = default;

const skeleton::Skeleton& Refiner::skeleton() const { return state_->skeleton; }
const Options& Refiner::options() const { return state_->options; }
int64_t Refiner::frames_pushed() const { return state_->frames_pushed; }
int Refiner::lag_frames() const { return state_->lag_frames; }
const filters::BankState* Refiner::filter_state() const {
  return UsesBank(state_->options.method) ? &state_->bank_state : nullptr;
}

const Eigen::VectorXd& Refiner::reference_lengths_m() const { return state_->ReferenceLengths(); }

absl::StatusOr<Refiner> Refiner::Create(skeleton::Skeleton skeleton, Options options) {
  if (absl::Status valid = options.Validate(skeleton); !valid.ok()) return valid;
  auto state = std::make_unique<State>();
  const int J = skeleton.joint_count();
  state->lag_frames = LagFrames(options);
  options.filter.method = FilterMethodOf(options);
  options.filter.model.nominal_rate_hz = options.nominal_rate_hz;
  if (state->lag_frames > 0 && options.smoothing_process_noise > 0.0) {
    options.filter.model.process_noise = options.smoothing_process_noise;
  }
  if (options.process_noise_rate_hz > 0.0) {
    // Options::process_noise_rate_hz; the factor is exactly 1 at the tuning rate.
    options.filter.model.process_noise *= options.nominal_rate_hz / options.process_noise_rate_hz;
  }
  options.one_euro.nominal_rate_hz = options.nominal_rate_hz;

  absl::StatusOr<filters::FilterBank> bank = filters::FilterBank::Create(J, options.filter);
  if (!bank.ok()) return bank.status();
  state->bank = *std::move(bank);
  state->bank_state = state->bank->InitialState();

  if (state->lag_frames > 0) {
    absl::StatusOr<filters::FixedLagSmoother> smoother =
        filters::FixedLagSmoother::Create(J, {state->lag_frames});
    if (!smoother.ok()) return smoother.status();
    state->smoother = *std::move(smoother);
    state->lag_state = state->smoother->InitialState();
  }
  state->ring_sequence.assign(state->lag_frames + 1, 0);
  state->ring_report.assign(state->lag_frames + 1, FrameReport{});
  state->ring_observed = Eigen::MatrixXd::Zero(J, state->lag_frames + 1);
  state->placement = JointPlacement(skeleton);
  state->output_m = motion::Positions::Zero(3, J);
  state->observed.assign(J, false);

  absl::StatusOr<optimise::BoneLengthEstimator> estimator = optimise::BoneLengthEstimator::Create(
      skeleton, options.bone_estimator, options.nominal_rate_hz);
  if (!estimator.ok()) return estimator.status();
  state->estimator = *std::move(estimator);
  state->given_lengths_m = Eigen::VectorXd::Constant(skeleton.bone_count(), kNaN);
  if (options.bone_lengths == BoneLengthSource::kGiven &&
      !options.reference_bone_lengths_m.empty()) {
    state->given_lengths_m = Eigen::Map<const Eigen::VectorXd>(
        options.reference_bone_lengths_m.data(), skeleton.bone_count());
  }

  if (Projects(options.method)) {
    absl::StatusOr<optimise::BoneProjection> projection =
        optimise::BoneProjection::Create(skeleton, options.projection);
    if (!projection.ok()) return projection.status();
    state->projection = *std::move(projection);
  }
  if (IsDe(options.method)) {
    absl::StatusOr<optimise::DifferentialEvolution> evolution =
        optimise::DifferentialEvolution::Create(3 * J, options.evolution);
    if (!evolution.ok()) return evolution.status();
    state->evolution = *std::move(evolution);
    absl::StatusOr<optimise::BoneObjective> objective =
        optimise::BoneObjective::Create(skeleton, options.objective);
    if (!objective.ok()) return objective.status();
    state->objective = *std::move(objective);
    state->previous_best = Eigen::VectorXd::Zero(3 * J);
    state->previous_anchor_m = motion::Positions::Zero(3, J);
    state->lower_ = Eigen::VectorXd::Zero(3 * J);
    state->upper_ = Eigen::VectorXd::Zero(3 * J);
  }
  if (options.method == Method::kOneEuro) {
    absl::StatusOr<filters::OneEuroFilter> one_euro =
        filters::OneEuroFilter::Create(options.one_euro);
    if (!one_euro.ok()) return one_euro.status();
    state->one_euro = *std::move(one_euro);
    state->one_euro_states.assign(3 * J, filters::OneEuroFilter::State{});
  }
  absl::StatusOr<angles::JointAngles> joint_angles =
      angles::JointAngles::Create(skeleton, options.angles);
  if (!joint_angles.ok()) return joint_angles.status();
  state->angles = *std::move(joint_angles);

  state->rng.seed(options.seed);
  state->held_m = motion::Positions::Constant(3, J, kNaN);
  state->estimate_m = motion::Positions::Zero(3, J);
  state->masked_m = motion::Positions::Zero(3, J);
  state->covariances_m2.assign(J, Eigen::Matrix3d::Identity());
  state->measurement_covariances_m2.assign(
      J, Eigen::Matrix3d(options.filter.measurement_noise.variances_m2.asDiagonal()));
  state->skeleton = std::move(skeleton);
  state->options = std::move(options);
  return Refiner(std::move(state));
}

// The DE stage of TKF+DE, TKF_U-DE and TKF_G-DE on estimate_m (= χ, the TKF
// output), writing the refined pose back into estimate_m.
void Refiner::State::RunEvolution(const motion::Frame& frame, FrameReport& report) {
  const int J = joint_count();
  const Eigen::VectorXd& reference = ReferenceLengths();
  if (!reference.array().isFinite().any()) return;
  // Joints the filter has not seen yet join the search where the skeleton
  // places them (with σ = kPlacedJointSigmaM); they are placed anew after it.
  placement.Place(reference, estimate_m);
  if (!objective->SetReferenceLengths(reference).ok()) return;
  // S' (§3.1): the data term pulls the pose towards the filter's χ_j, weighted by P_j⁻¹.
  if (options.objective.data_weight_m > 0.0 &&
      !objective->SetDataTerm(estimate_m, covariances_m2).ok())
    return;
  Eigen::Map<const Eigen::VectorXd> anchor(estimate_m.data(), 3 * J);

  switch (options.method) {
    case Method::kTobitGaussianDe:
      // (27) population from the TKF's predictive distribution N(χ_j, P_j).
      evolution->InitialiseGaussian(anchor, covariances_m2, rng);
      break;
    case Method::kTobitUniformDe:
      // (28) uniform within the TKF band; before the band exists (the first
      // N frames) a box of ±uniform_box_sigmas position SDs around χ_j.
      for (int j = 0; j < J; ++j) {
        const filters::JointState& joint = bank_state.joints[j];
        for (int i = 0; i < 3; ++i) {
          double lower = joint.band_lower_m[i], upper = joint.band_upper_m[i];
          if (!std::isfinite(lower) || !std::isfinite(upper)) {
            const double half = options.uniform_box_sigmas * std::sqrt(covariances_m2[j](i, i));
            lower = estimate_m(i, j) - half;
            upper = estimate_m(i, j) + half;
          }
          lower_[3 * j + i] = lower;
          upper_[3 * j + i] = upper;
        }
      }
      evolution->InitialiseUniform(lower_, upper_, rng);
      MOCAP_CHECK_OK(evolution->SetBounds(lower_, upper_));
      break;
    default: {
      // TKF+DE: DE on the measurement itself (Das et al. combine a filter and
      // a DE run on the data), population N(y_j, R); missing joints from χ.
      for (int j = 0; j < J; ++j) {
        if (!bank->IsMissing(frame, j)) {
          masked_m.col(j) = frame.positions_m.col(j);
          covariances_m2[j] = options.filter.measurement_noise.variances_m2.asDiagonal();
        } else {
          masked_m.col(j) = estimate_m.col(j);
        }
      }
      evolution->InitialiseGaussian(Eigen::Map<const Eigen::VectorXd>(masked_m.data(), 3 * J),
                                    covariances_m2, rng);
      break;
    }
  }
  // The population is carried across frames: the last frame's best member,
  // moved with the filter, replaces member 0.
  if (has_previous_best) {
    Eigen::Ref<Eigen::MatrixXd> population = evolution->mutable_population();
    for (int j = 0; j < J; ++j) {
      population.col(0).segment<3>(3 * j) =
          previous_best.segment<3>(3 * j) + estimate_m.col(j) - previous_anchor_m.col(j);
    }
    if (options.method == Method::kTobitUniformDe) {
      population.col(0) = population.col(0).cwiseMax(lower_).cwiseMin(upper_);
    }
  }
  // All NP trials of a generation at once (BoneObjective::Evaluate: the same
  // bits as one at a time, cheaper per trial).
  const optimise::DifferentialEvolution::Summary& summary = evolution->RunBatch(
      [this](const Eigen::Ref<const Eigen::MatrixXd>& candidates,
             Eigen::Ref<Eigen::VectorXd> values) { objective->Evaluate(candidates, values); },
      rng);
  report.optimiser_generations = summary.generations;
  report.optimiser_evaluations = summary.evaluations;
  previous_best = summary.best;
  previous_anchor_m = estimate_m;
  has_previous_best = true;

  Eigen::Map<const motion::Positions> best(summary.best.data(), 3, J);
  if (options.method == Method::kTobitPlusDe) {
    // x_j = ζ_j x_TKF + (1 − ζ_j) x_DE, ζ_j = clip(1 − |v̂_j|/v_ref, ζ_min, ζ_max).
    for (int j = 0; j < J; ++j) {
      const double speed = bank_state.joints[j].velocity_mps().norm();
      const double zeta = std::clamp(1.0 - speed / options.plus_de_reference_speed_mps,
                                     options.plus_de_min_weight, options.plus_de_max_weight);
      estimate_m.col(j) = zeta * estimate_m.col(j) + (1.0 - zeta) * best.col(j);
    }
  } else {
    estimate_m = best;
  }
  for (int j = 0; j < J; ++j) {
    if (!bank_state.joints[j].initialized) estimate_m.col(j).setConstant(kNaN);
  }
}

void Refiner::State::Finish(const motion::Positions& positions_m, uint64_t sequence,
                            int64_t time_us, const FrameReport& report,
                            const std::vector<bool>& observed_joints, RefinedFrame& out) {
  out.sequence = sequence;
  out.capture_time_us = time_us;
  out.report = report;
  output_m = positions_m;
  placement.Place(ReferenceLengths(), output_m);
  for (int j = 0; j < joint_count(); ++j) {
    if (!positions_m.col(j).allFinite()) {
      covariances_m2[j] = Eigen::Matrix3d::Identity() * (kPlacedJointSigmaM * kPlacedJointSigmaM);
    }
  }
  FillRefinedFrame(skeleton, *angles, output_m, covariances_m2, ReferenceLengths(), out);
  out.joint_observed = observed_joints;
}

absl::Status Refiner::Push(uint64_t sequence, const motion::Frame& frame,
                           std::vector<RefinedFrame>& out) {
  RefinedFrame refined;
  absl::StatusOr<bool> ready = Push(sequence, frame, refined);
  if (!ready.ok()) return ready.status();
  if (*ready) out.push_back(std::move(refined));
  return absl::OkStatus();
}

absl::StatusOr<bool> Refiner::Push(uint64_t sequence, const motion::Frame& frame,
                                   RefinedFrame& out) {
  State& s = *state_;
  const int J = s.joint_count();
  if (frame.joint_count() != J || frame.positions_m.rows() != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame ", sequence, " has ", frame.positions_m.size(),
                     " coordinates; skeleton '", s.skeleton.name(), "' needs ", 3 * J));
  }
  if (frame.confidence.size() != 0 && frame.confidence.size() != J) {
    return absl::InvalidArgumentError(absl::StrCat(
        "frame ", sequence, " has ", frame.confidence.size(), " confidences; expected 0 or ", J));
  }
  FrameReport report;
  for (int j = 0; j < J; ++j) {
    s.observed[j] = !s.bank->IsMissing(frame, j);
    if (!s.observed[j]) {
      ++report.missing_joints;
      s.masked_m.col(j).setConstant(kNaN);
    } else {
      s.masked_m.col(j) = frame.positions_m.col(j);
      s.held_m.col(j) = frame.positions_m.col(j);
    }
  }
  const Method method = s.options.method;
  ++s.frames_pushed;

  if (!UsesBank(method)) {
    if (method == Method::kOneEuro) {
      for (int j = 0; j < J; ++j) {
        if (!std::isfinite(s.masked_m(0, j))) continue;
        for (int i = 0; i < 3; ++i) {
          s.held_m(i, j) = s.one_euro->Filter(frame.positions_m(i, j), frame.capture_time_us,
                                              s.one_euro_states[3 * j + i]);
        }
      }
    }
    const double sigma_m2 = s.options.filter.measurement_noise.variances_m2.mean();
    for (int j = 0; j < J; ++j) s.covariances_m2[j] = Eigen::Matrix3d::Identity() * sigma_m2;
    if (s.options.bone_lengths == BoneLengthSource::kFromRaw) s.estimator->Add(s.masked_m);
    s.Finish(s.held_m, sequence, frame.capture_time_us, report, s.observed, out);
    return true;
  }

  const filters::JointCounters before = filters::TotalCounters(s.bank_state);
  if (absl::Status stepped = s.bank->Step(frame, s.bank_state); !stepped.ok()) return stepped;
  const filters::JointCounters after = filters::TotalCounters(s.bank_state);
  report.coasting_joints = static_cast<int>(after.coasting - before.coasting);
  for (int j = 0; j < J; ++j) {
    if (!std::isfinite(s.masked_m(0, j))) continue;
    const filters::JointState& joint = s.bank_state.joints[j];
    for (int i = 0; i < 3; ++i) {
      const double y = frame.positions_m(i, j);
      if (y < joint.band_lower_m[i] || y > joint.band_upper_m[i]) ++report.censored_axes;
    }
  }
  CopyFilteredPositions(s.bank_state, s.estimate_m);
  s.CollectCovariances();

  // Reference bone lengths: from the raw input or the filter output, each
  // with the frame's missing joints left out.
  if (NeedsReference(method) && s.options.bone_lengths != BoneLengthSource::kGiven) {
    // The range guard's moments come from the raw input (bone_length_estimator.h, E5).
    if (s.options.debias_bone_lengths) s.estimator->ObserveRaw(s.masked_m);
    if (s.options.bone_lengths == BoneLengthSource::kFromFilter) {
      for (int j = 0; j < J; ++j) {
        if (std::isfinite(s.masked_m(0, j))) s.masked_m.col(j) = s.estimate_m.col(j);
        // Debiasing needs a covariance that describes the error: a joint
        // whose P still exceeds R (right after a dropout) is left out.
        if (s.options.debias_bone_lengths &&
            s.covariances_m2[j].trace() > s.measurement_covariances_m2[j].trace()) {
          s.masked_m.col(j).setConstant(kNaN);
        }
      }
    }
    if (!s.options.debias_bone_lengths) {
      s.estimator->Add(s.masked_m);
    } else if (s.options.bone_lengths == BoneLengthSource::kFromFilter) {
      s.estimator->Add(s.masked_m, s.covariances_m2, s.options.bone_debias_fraction);
    } else {
      s.estimator->Add(s.masked_m, s.measurement_covariances_m2, s.options.bone_debias_fraction);
    }
  }

  if (IsDe(method)) {
    s.RunEvolution(frame, report);
    s.CollectCovariances();
  } else if (Projects(method) && s.lag_frames == 0) {
    // With a lag the projection runs on the smoothed pose below instead: the
    // smoother needs the filter's own estimates (feeding a projection back
    // into them biased the fixed-lag RTS, measured in docs/methods.md).
    // Joints not seen yet stay out of the projection (bone_projection.h) and
    // are placed from the skeleton when the result is made.
    const Eigen::VectorXd& reference = s.ReferenceLengths();
    if (reference.array().isFinite().any()) {
      const optimise::BoneProjection::Summary projected =
          s.projection->Project(s.estimate_m, s.covariances_m2, reference, &s.estimate_m);
      report.optimiser_generations = projected.iterations;
      if (method == Method::kDefault && s.options.projection_feedback) {
        MOCAP_CHECK_OK(s.bank->SetPositions(s.estimate_m, s.bank_state));
      }
    }
  }

  if (s.lag_frames == 0) {
    s.Finish(s.estimate_m, sequence, frame.capture_time_us, report, s.observed, out);
    return true;
  }

  // Fixed lag: keep this frame's tag, emit frame k − L smoothed given k.
  const int slots = s.lag_frames + 1;
  const int slot = static_cast<int>((s.frames_pushed - 1) % slots);
  s.ring_sequence[slot] = sequence;
  s.ring_report[slot] = report;
  for (int j = 0; j < J; ++j) s.ring_observed(j, slot) = s.observed[j] ? 1.0 : 0.0;
  if (absl::Status pushed = s.smoother->Push(s.bank_state, s.lag_state); !pushed.ok()) {
    return pushed;
  }
  if (!s.lag_state.has_output) return false;
  for (int j = 0; j < J; ++j) {
    s.estimate_m.col(j) = s.lag_state.position_m(j);
    s.covariances_m2[j] = s.lag_state.position_covariance_m2(j);
  }
  if (Projects(method)) {
    const Eigen::VectorXd& reference = s.ReferenceLengths();
    if (reference.array().isFinite().any()) {
      s.projection->Project(s.estimate_m, s.covariances_m2, reference, &s.estimate_m);
    }
  }
  const int output_slot = static_cast<int>(s.lag_state.output_frame_index % slots);
  s.Finish(s.estimate_m, s.ring_sequence[output_slot], s.lag_state.output_capture_time_us,
           s.ring_report[output_slot], s.RingObserved(output_slot), out);
  return true;
}

void Refiner::Flush(std::vector<RefinedFrame>& out) {
  State& s = *state_;
  if (s.lag_frames == 0 || s.lag_state.count == 0) return;
  const std::vector<motion::Positions> window = s.smoother->SmoothWindow(s.lag_state);
  const int slots = s.lag_frames + 1;
  // The window's oldest frame was emitted already once the window was full.
  const int64_t first_index = s.frames_pushed - static_cast<int64_t>(window.size());
  const size_t skip = s.lag_state.has_output ? 1 : 0;
  // The frames still held have no smoothed covariance of their own; the
  // projection weighs them with the newest filtered covariances.
  s.CollectCovariances();
  for (size_t w = skip; w < window.size(); ++w) {
    s.estimate_m = window[w];
    if (Projects(s.options.method)) {
      const Eigen::VectorXd& reference = s.ReferenceLengths();
      if (reference.array().isFinite().any()) {
        s.projection->Project(s.estimate_m, s.covariances_m2, reference, &s.estimate_m);
      }
    }
    const int64_t index = first_index + static_cast<int64_t>(w);
    const int slot = static_cast<int>(index % slots);
    const int time_slot =
        static_cast<int>((s.lag_state.newest - (window.size() - 1 - w) + slots) % slots);
    out.emplace_back();
    s.Finish(s.estimate_m, s.ring_sequence[slot], s.lag_state.capture_time_us[time_slot],
             s.ring_report[slot], s.RingObserved(slot), out.back());
  }
  // Nothing is held any more: a second Flush emits nothing.
  s.lag_state = s.smoother->InitialState();
}

}  // namespace mocap::pipeline
