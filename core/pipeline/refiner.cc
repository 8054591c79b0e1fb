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

int LagFrames(const Options& options) {
  if (options.lag_ms <= 0) return 0;
  return std::max(1,
                  static_cast<int>(std::lround(options.lag_ms * 1e-3 * options.nominal_rate_hz)));
}

// The options the stages run with (Refiner::State::resolved): the filter
// bank's method from the spec, the nominal rate into the filter and One
// Euro, and under a lag the smoothing q as the filter's (the smoother shares
// its model).
Options Resolve(const Options& options, const MethodSpec& spec, int lag_frames) {
  Options resolved = lag_frames > 0 ? SmoothingOptions(options) : options;
  resolved.filter.method = spec.FilterMethodOf(options.default_filter);
  resolved.filter.model.nominal_rate_hz = options.nominal_rate_hz;
  if (options.process_noise_rate_hz > 0.0) {
    // Options::process_noise_rate_hz; the factor is exactly 1 at the tuning rate.
    resolved.filter.model.process_noise *= options.nominal_rate_hz / options.process_noise_rate_hz;
  }
  resolved.one_euro.nominal_rate_hz = options.nominal_rate_hz;
  return resolved;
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

Options SmoothingOptions(const Options& options) {
  Options smoothing = options;
  if (options.smoothing_process_noise > 0.0) {
    smoothing.filter.model.process_noise = options.smoothing_process_noise;
  }
  if (!options.smoothing_adaptive_noise) smoothing.filter.adaptive_noise.measurement = false;
  return smoothing;
}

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
  const MethodSpec* spec = FindMethodSpec(method);
  if (spec == nullptr) {
    return absl::InvalidArgumentError(
        absl::StrCat("method ", static_cast<int>(method), " is not a pipeline::Method"));
  }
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
  if (lag_ms > 0 && !spec->supports_lag) {
    return absl::InvalidArgumentError(absl::StrCat("method ", MethodName({method, bone_lengths}),
                                                   " does not support lag_ms > 0"));
  }
  if (bone_lengths == BoneLengthSource::kGiven && spec->uses_bone_lengths()) {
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
const filters::FilterBank::Options& Refiner::filter_options() const {
  return state_->resolved.filter;
}
int64_t Refiner::frames_pushed() const { return state_->frames_pushed; }
int Refiner::lag_frames() const { return state_->lag_frames; }
const filters::BankState* Refiner::filter_state() const {
  return state_->spec->uses_filter_bank() ? &state_->bank_state : nullptr;
}

const Eigen::VectorXd& Refiner::reference_lengths_m() const { return state_->ReferenceLengths(); }

absl::StatusOr<Refiner> Refiner::Create(skeleton::Skeleton skeleton, Options options) {
  if (absl::Status valid = options.Validate(skeleton); !valid.ok()) return valid;
  const MethodSpec& spec = SpecOf(options.method);
  const int J = skeleton.joint_count();
  const int lag_frames = LagFrames(options);
  Options resolved = Resolve(options, spec, lag_frames);

  absl::StatusOr<filters::FilterBank> bank = filters::FilterBank::Create(J, resolved.filter);
  if (!bank.ok()) return bank.status();
  absl::StatusOr<optimise::BoneLengthEstimator> estimator = optimise::BoneLengthEstimator::Create(
      skeleton, resolved.bone_estimator, resolved.nominal_rate_hz);
  if (!estimator.ok()) return estimator.status();
  absl::StatusOr<angles::JointAngles> joint_angles =
      angles::JointAngles::Create(skeleton, resolved.angles);
  if (!joint_angles.ok()) return joint_angles.status();
  auto projection = [&]() {
    return optimise::BoneProjection::Create(skeleton, resolved.projection);
  };

  // The stages of the method's row, in the order Push runs them.
  std::vector<Stage> stages;
  if (spec.filter == FilterKind::kOneEuro) {
    absl::StatusOr<filters::OneEuroFilter> one_euro =
        filters::OneEuroFilter::Create(resolved.one_euro);
    if (!one_euro.ok()) return one_euro.status();
    stages.push_back(OneEuroStage{*std::move(one_euro)});
  }
  if (!spec.uses_filter_bank()) {
    stages.push_back(HoldStage{});
  } else {
    stages.push_back(FilterStage{});
    if (spec.uses_bone_lengths() && resolved.bone_lengths != BoneLengthSource::kGiven) {
      stages.push_back(LengthStage{});
    }
    if (spec.runs_de()) {
      absl::StatusOr<optimise::DifferentialEvolution> evolution =
          optimise::DifferentialEvolution::Create(3 * J, resolved.evolution);
      if (!evolution.ok()) return evolution.status();
      absl::StatusOr<optimise::BoneObjective> objective =
          optimise::BoneObjective::Create(skeleton, resolved.objective);
      if (!objective.ok()) return objective.status();
      stages.push_back(
          EvolutionStage{spec.bone_stage, *std::move(evolution), *std::move(objective)});
    }
    // With a lag the projection runs on the smoothed pose instead (LagStage):
    // the smoother needs the filter's own estimates (feeding a projection back
    // into them biased the fixed-lag RTS, measured in docs/methods.md).
    if (spec.projects() && lag_frames == 0) {
      absl::StatusOr<optimise::BoneProjection> projected = projection();
      if (!projected.ok()) return projected.status();
      stages.push_back(ProjectionStage{*std::move(projected),
                                       spec.feeds_back_projection && resolved.projection_feedback});
    }
    if (lag_frames > 0) {
      absl::StatusOr<filters::FixedLagSmoother> smoother =
          filters::FixedLagSmoother::Create(J, {lag_frames});
      if (!smoother.ok()) return smoother.status();
      LagStage lag{*std::move(smoother), std::nullopt};
      if (spec.projects()) {
        absl::StatusOr<optimise::BoneProjection> projected = projection();
        if (!projected.ok()) return projected.status();
        lag.projection = *std::move(projected);
      }
      stages.push_back(std::move(lag));
    }
  }

  auto state =
      std::make_unique<State>(std::move(skeleton), std::move(options), std::move(resolved), spec,
                              *std::move(bank), *std::move(estimator), *std::move(joint_angles));
  State& s = *state;
  const Options& o = s.resolved;
  s.lag_frames = lag_frames;
  s.stages = std::move(stages);
  s.bank_state = s.bank.InitialState();
  if (LagStage* lag = s.lag_stage(); lag != nullptr) s.lag_state = lag->smoother.InitialState();
  s.ring_sequence.assign(lag_frames + 1, 0);
  s.ring_report.assign(lag_frames + 1, FrameReport{});
  s.ring_observed = Eigen::MatrixXd::Zero(J, lag_frames + 1);
  s.placement = JointPlacement(s.skeleton);
  s.output_m = motion::Positions::Zero(3, J);
  s.observed.assign(J, false);

  s.given_lengths_m = Eigen::VectorXd::Constant(s.skeleton.bone_count(), kNaN);
  if (o.bone_lengths == BoneLengthSource::kGiven && !o.reference_bone_lengths_m.empty()) {
    s.given_lengths_m = Eigen::Map<const Eigen::VectorXd>(o.reference_bone_lengths_m.data(),
                                                          s.skeleton.bone_count());
  }
  if (spec.runs_de()) {
    s.previous_best = Eigen::VectorXd::Zero(3 * J);
    s.previous_anchor_m = motion::Positions::Zero(3, J);
    s.lower_ = Eigen::VectorXd::Zero(3 * J);
    s.upper_ = Eigen::VectorXd::Zero(3 * J);
  }
  if (spec.filter == FilterKind::kOneEuro) {
    s.one_euro_states.assign(3 * J, filters::OneEuroFilter::State{});
  }

  s.rng.seed(o.seed);
  s.held_m = motion::Positions::Constant(3, J, kNaN);
  s.estimate_m = motion::Positions::Zero(3, J);
  s.masked_m = motion::Positions::Zero(3, J);
  s.covariances_m2.assign(J, Eigen::Matrix3d::Identity());
  s.measurement_covariances_m2.assign(
      J, Eigen::Matrix3d(o.filter.measurement_noise.variances_m2.asDiagonal()));
  return Refiner(std::move(state));
}

absl::Status OneEuroStage::Run(Refiner::State& s, StagePass& pass) {
  const motion::Frame& frame = *pass.frame;
  for (int j = 0; j < s.joint_count(); ++j) {
    if (!std::isfinite(s.masked_m(0, j))) continue;
    for (int i = 0; i < 3; ++i) {
      s.held_m(i, j) = filter.Filter(frame.positions_m(i, j), frame.capture_time_us,
                                     s.one_euro_states[3 * j + i]);
    }
  }
  return absl::OkStatus();
}

absl::Status HoldStage::Run(Refiner::State& s, StagePass& pass) {
  const double sigma_m2 = s.resolved.filter.measurement_noise.variances_m2.mean();
  for (int j = 0; j < s.joint_count(); ++j) {
    s.covariances_m2[j] = Eigen::Matrix3d::Identity() * sigma_m2;
  }
  // The raw input's lengths when asked for (bone_error_m reports against them).
  if (s.resolved.bone_lengths == BoneLengthSource::kFromRaw) s.estimator.Add(s.masked_m);
  pass.pose = &s.held_m;
  return absl::OkStatus();
}

absl::Status FilterStage::Run(Refiner::State& s, StagePass& pass) {
  const motion::Frame& frame = *pass.frame;
  const filters::JointCounters before = filters::TotalCounters(s.bank_state);
  if (absl::Status stepped = s.bank.Step(frame, s.bank_state); !stepped.ok()) return stepped;
  const filters::JointCounters after = filters::TotalCounters(s.bank_state);
  pass.report.coasting_joints = static_cast<int>(after.coasting - before.coasting);
  for (int j = 0; j < s.joint_count(); ++j) {
    if (!std::isfinite(s.masked_m(0, j))) continue;
    const filters::JointState& joint = s.bank_state.joints[j];
    for (int i = 0; i < 3; ++i) {
      const double y = frame.positions_m(i, j);
      if (y < joint.band_lower_m[i] || y > joint.band_upper_m[i]) ++pass.report.censored_axes;
    }
  }
  CopyFilteredPositions(s.bank_state, s.estimate_m);
  s.CollectCovariances();
  if (s.resolved.filter.adaptive_noise.measurement) {  // R per joint as the bank learns it
    for (int j = 0; j < s.joint_count(); ++j) {
      s.measurement_covariances_m2[j] = s.bank_state.joints[j].noise.variance_m2.asDiagonal();
    }
  }
  pass.pose = &s.estimate_m;
  return absl::OkStatus();
}

// Reference bone lengths: from the raw input or the filter output, each
// with the frame's missing joints left out.
absl::Status LengthStage::Run(Refiner::State& s, StagePass&) {
  const Options& o = s.resolved;
  // The range guard's moments come from the raw input (bone_length_estimator.h, E5).
  if (o.debias_bone_lengths) s.estimator.ObserveRaw(s.masked_m);
  if (o.bone_lengths == BoneLengthSource::kFromFilter) {
    for (int j = 0; j < s.joint_count(); ++j) {
      if (std::isfinite(s.masked_m(0, j))) s.masked_m.col(j) = s.estimate_m.col(j);
      // Debiasing needs a covariance that describes the error: a joint
      // whose P still exceeds R (right after a dropout) is left out.
      if (o.debias_bone_lengths &&
          s.covariances_m2[j].trace() > s.measurement_covariances_m2[j].trace()) {
        s.masked_m.col(j).setConstant(kNaN);
      }
    }
  }
  if (!o.debias_bone_lengths) {
    s.estimator.Add(s.masked_m);
  } else if (o.bone_lengths == BoneLengthSource::kFromFilter) {
    s.estimator.Add(s.masked_m, s.covariances_m2, o.bone_debias_fraction);
  } else {
    s.estimator.Add(s.masked_m, s.measurement_covariances_m2, o.bone_debias_fraction);
  }
  return absl::OkStatus();
}

// The DE stage of TKF+DE, TKF_U-DE and TKF_G-DE on estimate_m (= χ, the TKF
// output), writing the refined pose back into estimate_m.
absl::Status EvolutionStage::Run(Refiner::State& s, StagePass& pass) {
  const motion::Frame& frame = *pass.frame;
  const Options& options = s.resolved;
  const int J = s.joint_count();
  const Eigen::VectorXd& reference = s.ReferenceLengths();
  motion::Positions& estimate_m = s.estimate_m;
  std::vector<Eigen::Matrix3d>& covariances_m2 = s.covariances_m2;
  const auto done = [&s] {
    s.CollectCovariances();
    return absl::OkStatus();
  };
  if (!reference.array().isFinite().any()) return done();
  // Joints the filter has not seen yet join the search where the skeleton
  // places them (with σ = kPlacedJointSigmaM); they are placed anew after it.
  s.placement.Place(reference, estimate_m);
  if (!objective.SetReferenceLengths(reference).ok()) return done();
  // S' (§3.1): the data term pulls the pose towards the filter's χ_j, weighted by P_j⁻¹.
  if (options.objective.data_weight_m > 0.0 &&
      !objective.SetDataTerm(estimate_m, covariances_m2).ok())
    return done();
  Eigen::Map<const Eigen::VectorXd> anchor(estimate_m.data(), 3 * J);

  switch (variant) {
    case BoneStage::kGaussianDe:
      // (27) population from the TKF's predictive distribution N(χ_j, P_j).
      evolution.InitialiseGaussian(anchor, covariances_m2, s.rng);
      break;
    case BoneStage::kUniformDe:
      // (28) uniform within the TKF band; before the band exists (the first
      // N frames) a box of ±uniform_box_sigmas position SDs around χ_j.
      for (int j = 0; j < J; ++j) {
        const filters::JointState& joint = s.bank_state.joints[j];
        for (int i = 0; i < 3; ++i) {
          double lower = joint.band_lower_m[i], upper = joint.band_upper_m[i];
          if (!std::isfinite(lower) || !std::isfinite(upper)) {
            const double half = options.uniform_box_sigmas * std::sqrt(covariances_m2[j](i, i));
            lower = estimate_m(i, j) - half;
            upper = estimate_m(i, j) + half;
          }
          s.lower_[3 * j + i] = lower;
          s.upper_[3 * j + i] = upper;
        }
      }
      evolution.InitialiseUniform(s.lower_, s.upper_, s.rng);
      MOCAP_CHECK_OK(evolution.SetBounds(s.lower_, s.upper_));
      break;
    default: {
      // TKF+DE: DE on the measurement itself (Das et al. combine a filter and
      // a DE run on the data), population N(y_j, R); missing joints from χ.
      for (int j = 0; j < J; ++j) {
        if (!s.bank.IsMissing(frame, j)) {
          s.masked_m.col(j) = frame.positions_m.col(j);
          covariances_m2[j] = s.measurement_covariances_m2[j];
        } else {
          s.masked_m.col(j) = estimate_m.col(j);
        }
      }
      evolution.InitialiseGaussian(Eigen::Map<const Eigen::VectorXd>(s.masked_m.data(), 3 * J),
                                   covariances_m2, s.rng);
      break;
    }
  }
  // The population is carried across frames: the last frame's best member,
  // moved with the filter, replaces member 0.
  if (s.has_previous_best) {
    Eigen::Ref<Eigen::MatrixXd> population = evolution.mutable_population();
    for (int j = 0; j < J; ++j) {
      population.col(0).segment<3>(3 * j) =
          s.previous_best.segment<3>(3 * j) + estimate_m.col(j) - s.previous_anchor_m.col(j);
    }
    if (variant == BoneStage::kUniformDe) {
      population.col(0) = population.col(0).cwiseMax(s.lower_).cwiseMin(s.upper_);
    }
  }
  // All NP trials of a generation at once (BoneObjective::Evaluate: the same
  // bits as one at a time, cheaper per trial).
  const optimise::DifferentialEvolution::Summary& summary = evolution.RunBatch(
      [this](const Eigen::Ref<const Eigen::MatrixXd>& candidates,
             Eigen::Ref<Eigen::VectorXd> values) { objective.Evaluate(candidates, values); },
      s.rng);
  pass.report.optimiser_generations = summary.generations;
  pass.report.optimiser_evaluations = summary.evaluations;
  s.previous_best = summary.best;
  s.previous_anchor_m = estimate_m;
  s.has_previous_best = true;

  Eigen::Map<const motion::Positions> best(summary.best.data(), 3, J);
  if (variant == BoneStage::kPlusDe) {
    // x_j = ζ_j x_TKF + (1 − ζ_j) x_DE, ζ_j = clip(1 − |v̂_j|/v_ref, ζ_min, ζ_max).
    for (int j = 0; j < J; ++j) {
      const double speed = s.bank_state.joints[j].velocity_mps().norm();
      const double zeta = std::clamp(1.0 - speed / options.plus_de_reference_speed_mps,
                                     options.plus_de_min_weight, options.plus_de_max_weight);
      estimate_m.col(j) = zeta * estimate_m.col(j) + (1.0 - zeta) * best.col(j);
    }
  } else {
    estimate_m = best;
  }
  for (int j = 0; j < J; ++j) {
    if (!s.bank_state.joints[j].initialized) estimate_m.col(j).setConstant(kNaN);
  }
  return done();
}

// Joints not seen yet stay out of the projection (bone_projection.h) and are
// placed from the skeleton when the result is made.
absl::Status ProjectionStage::Run(Refiner::State& s, StagePass& pass) {
  const Eigen::VectorXd& reference = s.ReferenceLengths();
  if (reference.array().isFinite().any()) {
    const optimise::BoneProjection::Summary projected =
        projection.Project(s.estimate_m, s.covariances_m2, reference, &s.estimate_m);
    pass.report.optimiser_generations = projected.iterations;
    if (feedback) MOCAP_CHECK_OK(s.bank.SetPositions(s.estimate_m, s.bank_state));
  }
  return absl::OkStatus();
}

// Fixed lag: keep this frame's tag, emit frame k − L smoothed given k.
absl::Status LagStage::Run(Refiner::State& s, StagePass& pass) {
  const int J = s.joint_count();
  const int slots = s.lag_frames + 1;
  const int slot = static_cast<int>((s.frames_pushed - 1) % slots);
  s.ring_sequence[slot] = pass.sequence;
  s.ring_report[slot] = pass.report;
  for (int j = 0; j < J; ++j) s.ring_observed(j, slot) = s.observed[j] ? 1.0 : 0.0;
  if (absl::Status pushed = smoother.Push(s.bank_state, s.lag_state); !pushed.ok()) {
    return pushed;
  }
  if (!s.lag_state.has_output) {
    pass.ready = false;
    return absl::OkStatus();
  }
  for (int j = 0; j < J; ++j) {
    s.estimate_m.col(j) = s.lag_state.position_m(j);
    s.covariances_m2[j] = s.lag_state.position_covariance_m2(j);
  }
  if (projection.has_value()) {
    const Eigen::VectorXd& reference = s.ReferenceLengths();
    if (reference.array().isFinite().any()) {
      projection->Project(s.estimate_m, s.covariances_m2, reference, &s.estimate_m);
    }
  }
  const int output_slot = static_cast<int>(s.lag_state.output_frame_index % slots);
  pass.pose = &s.estimate_m;
  pass.result_sequence = s.ring_sequence[output_slot];
  pass.result_time_us = s.lag_state.output_capture_time_us;
  pass.result_report = &s.ring_report[output_slot];
  pass.result_observed = &s.RingObserved(output_slot);
  return absl::OkStatus();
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
  FillRefinedFrame(skeleton, angles, output_m, covariances_m2, ReferenceLengths(), out);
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
  StagePass pass;
  pass.sequence = sequence;
  pass.frame = &frame;
  for (int j = 0; j < J; ++j) {
    s.observed[j] = !s.bank.IsMissing(frame, j);
    if (!s.observed[j]) {
      ++pass.report.missing_joints;
      s.masked_m.col(j).setConstant(kNaN);
    } else {
      s.masked_m.col(j) = frame.positions_m.col(j);
      s.held_m.col(j) = frame.positions_m.col(j);
    }
  }
  ++s.frames_pushed;
  // The result is this frame's unless a stage (the lag) says otherwise.
  pass.result_sequence = sequence;
  pass.result_time_us = frame.capture_time_us;
  pass.result_report = &pass.report;
  pass.result_observed = &s.observed;
  for (Stage& stage : s.stages) {
    absl::Status ran = std::visit([&](auto& run) { return run.Run(s, pass); }, stage);
    if (!ran.ok()) return ran;
    if (!pass.ready) return false;
  }
  s.Finish(*pass.pose, pass.result_sequence, pass.result_time_us, *pass.result_report,
           *pass.result_observed, out);
  return true;
}

void Refiner::Flush(std::vector<RefinedFrame>& out) {
  State& s = *state_;
  LagStage* lag = s.lag_stage();
  if (lag == nullptr || s.lag_state.count == 0) return;
  const std::vector<motion::Positions> window = lag->smoother.SmoothWindow(s.lag_state);
  const int slots = s.lag_frames + 1;
  // The window's oldest frame was emitted already once the window was full.
  const int64_t first_index = s.frames_pushed - static_cast<int64_t>(window.size());
  const size_t skip = s.lag_state.has_output ? 1 : 0;
  // The frames still held have no smoothed covariance of their own; the
  // projection weighs them with the newest filtered covariances.
  s.CollectCovariances();
  for (size_t w = skip; w < window.size(); ++w) {
    s.estimate_m = window[w];
    if (lag->projection.has_value()) {
      const Eigen::VectorXd& reference = s.ReferenceLengths();
      if (reference.array().isFinite().any()) {
        lag->projection->Project(s.estimate_m, s.covariances_m2, reference, &s.estimate_m);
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
  s.lag_state = lag->smoother.InitialState();
}

}  // namespace mocap::pipeline
