// Method names of the command line and reports, and each method's defaults.
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/pipeline/refiner.h"

namespace mocap::pipeline {
namespace {

struct NamedChoice {
  const char* name;
  MethodChoice choice;
};

const std::vector<NamedChoice>& NamedChoices() {
  using M = Method;
  using B = BoneLengthSource;
  static const auto* const kChoices = new std::vector<NamedChoice>{
      {"raw", {M::kRaw, B::kFromFilter}},
      {"kf", {M::kKalman, B::kFromFilter}},
      {"ekf", {M::kExtendedKalman, B::kFromFilter}},
      {"ukf", {M::kUnscentedKalman, B::kFromFilter}},
      {"tkf", {M::kTobit, B::kFromFilter}},
      {"tkf+de_raw", {M::kTobitPlusDe, B::kFromRaw}},
      {"tkf+de_tkf", {M::kTobitPlusDe, B::kFromFilter}},
      {"tkf+de_ref", {M::kTobitPlusDe, B::kGiven}},
      {"tkf_u-de_tkf", {M::kTobitUniformDe, B::kFromFilter}},
      {"tkf_u-de_ref", {M::kTobitUniformDe, B::kGiven}},
      {"tkf_g-de_tkf", {M::kTobitGaussianDe, B::kFromFilter}},
      {"tkf_g-de_ref", {M::kTobitGaussianDe, B::kGiven}},
      {"default", {M::kDefault, B::kFromFilter}},
      {"one_euro", {M::kOneEuro, B::kFromFilter}},
      {"kf+projection", {M::kKalmanProjection, B::kFromFilter}},
  };
  return *kChoices;
}

// Methods whose bone-length stage reads reference lengths; for the others the
// source is irrelevant and names carry no suffix.
bool UsesBoneLengths(Method method) {
  switch (method) {
    case Method::kTobitPlusDe:
    case Method::kTobitUniformDe:
    case Method::kTobitGaussianDe:
    case Method::kDefault:
    case Method::kKalmanProjection:
      return true;
    default:
      return false;
  }
}

}  // namespace

absl::StatusOr<MethodChoice> ParseMethodName(absl::string_view name) {
  for (const NamedChoice& named : NamedChoices()) {
    if (name == named.name) return named.choice;
  }
  // Our methods also take an explicit source: "default_ref", "kf+projection_raw".
  for (const NamedChoice& named : NamedChoices()) {
    const Method method = named.choice.method;
    if (method != Method::kDefault && method != Method::kKalmanProjection) continue;
    for (auto [suffix, source] : {std::pair{"_raw", BoneLengthSource::kFromRaw},
                                  std::pair{"_tkf", BoneLengthSource::kFromFilter},
                                  std::pair{"_ref", BoneLengthSource::kGiven}}) {
      if (name == absl::StrCat(named.name, suffix)) return MethodChoice{method, source};
    }
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown method '", name, "'; known: ", absl::StrJoin(MethodNames(), ", ")));
}

std::string MethodName(MethodChoice choice) {
  for (const NamedChoice& named : NamedChoices()) {
    if (named.choice.method == choice.method &&
        (named.choice.bone_lengths == choice.bone_lengths || !UsesBoneLengths(choice.method))) {
      return named.name;
    }
  }
  const char* suffix = choice.bone_lengths == BoneLengthSource::kFromRaw ? "_raw"
                       : choice.bone_lengths == BoneLengthSource::kGiven ? "_ref"
                                                                         : "_tkf";
  for (const NamedChoice& named : NamedChoices()) {
    if (named.choice.method == choice.method) return absl::StrCat(named.name, suffix);
  }
  return "unknown";
}

std::vector<std::string> MethodNames() {
  std::vector<std::string> names;
  for (const NamedChoice& named : NamedChoices()) names.push_back(named.name);
  return names;
}

bool SupportsLag(Method method) {
  switch (method) {
    case Method::kKalman:
    case Method::kExtendedKalman:
    case Method::kUnscentedKalman:
    case Method::kTobit:
    case Method::kDefault:
    case Method::kKalmanProjection:
      return true;
    default:
      return false;
  }
}

// Tuned values: `mocap-refine tune` on the CMU tuning clips 02_02, 07_01,
// 07_02 and 16_24 at 30 Hz with AWGN σ = 7 cm (docs/methods.md has the
// command); the evaluation reports on other clips. q in m²/s⁴ (piecewise
// white acceleration), κ in measurement σ.
constexpr double kTunedKalmanProcessNoise = 71.0;          // kf, and the filter of the paper's rows
constexpr double kTunedExtendedBandMargin = 2.4;           // ekf, ukf
constexpr double kTunedTobitBandMargin = 2.8;              // tkf and the TKF of the DE rows
constexpr double kTunedProjectionPeerProcessNoise = 84.0;  // kf+projection
constexpr double kTunedDefaultProcessNoise = 119.0;        // default (KF + fed-back projection)
constexpr double kMissingVelocityDecayS = 0.2;
constexpr double kTunedOneEuroMinCutoffHz = 0.5;
constexpr double kTunedOneEuroBeta = 2.7;

Options DefaultOptions(MethodChoice choice) {
  Options options;
  options.method = choice.method;
  options.bone_lengths = choice.bone_lengths;
  options.filter.model.process_noise = kTunedKalmanProcessNoise;
  // Through a dropout the velocity decays (filter_bank.h): the paper does not
  // say what a filter does without a measurement, and coasting at the last
  // velocity for up to a second (the dmocap dropouts) flies far off.
  options.filter.missing_velocity_decay_s = kMissingVelocityDecayS;
  switch (choice.method) {
    case Method::kExtendedKalman:
    case Method::kUnscentedKalman:
      options.filter.band_margin_sigmas = kTunedExtendedBandMargin;
      break;
    case Method::kTobit:
    case Method::kTobitPlusDe:
    case Method::kTobitUniformDe:
    case Method::kTobitGaussianDe:
      options.filter.band_margin_sigmas = kTunedTobitBandMargin;
      break;
    case Method::kKalmanProjection:
      options.filter.model.process_noise = kTunedProjectionPeerProcessNoise;
      break;
    case Method::kDefault:
      options.filter.model.process_noise = kTunedDefaultProcessNoise;
      // Tuned at 30 Hz; at other rates q keeps its velocity diffusion per
      // second (refiner.h). At 120 Hz on the tuning clips (AWGN): q 119 as
      // is 63.9 % joint reduction, 400 68.0 %, 476 (= 119 · 4) 67.9 %, 1500 67.0 %.
      options.process_noise_rate_hz = 30.0;
      options.default_filter = filters::FilterMethod::kKalman;
      break;
    case Method::kOneEuro:
      options.one_euro.min_cutoff_hz = kTunedOneEuroMinCutoffHz;
      options.one_euro.beta = kTunedOneEuroBeta;
      break;
    default:
      break;
  }
  // DE tuned on the tune clips (docs/benchmarks.md "Core, per frame"): NP = 12
  // and at most 60 generations per frame are as accurate as the budget of
  // algorithms.md §3.4 (NP = 50, 200 generations) for these warm-started
  // streaming searches, at a fifth of the cost; --params population_size = 50,
  // max_generations = 200 restores that budget. Stop after 20 generations
  // without improvement (eq. 25 read as §3.4).
  options.evolution.population_size = 12;
  options.evolution.max_generations = 60;
  options.evolution.stall_generations = 20;
  options.evolution.stall_tolerance = 1e-5;
  options.evolution.scale_factor = 0.5;
  options.evolution.crossover_rate = 0.9;
  if (choice.method == Method::kDefault) {
    // Ours: lengths from debiased squared lengths, a running mean that keeps
    // improving for the whole session.
    options.debias_bone_lengths = true;
    // Chosen on the tuning clips with the prior below as the best mean
    // reduction over AWGN and dmocap that keeps both bone RMSEs lowest
    // (0.6: 49.5/62.0 %, 0.7: 50.2/61.7 %, 0.8: 50.8/61.2 %, 1.0: 51.2/59.0 %;
    // bone RMSE 0.97/1.38, 0.87/1.60, 0.90/1.84, 1.22/2.43 cm).
    options.bone_debias_fraction = 0.7;
    // The whole-skeleton prior (bone_length_estimator.h, E4): lengths from the
    // first frame on, one scale from every bone, each bone shrunk towards its
    // share of it while it has few samples, left and right pooled. Tuning
    // clips, bone RMSE AWGN/dmocap: no prior 3.42/5.04 cm; prior weight 300:
    // 0.99/1.60, 1000: 0.97/1.38, 3000: 0.98/1.29 (symmetry 3000, f = 0.6);
    // symmetry 0 / 3000 / 10000 at 1000: 0.99 / 0.97 / 0.97 cm AWGN.
    options.bone_estimator.prior_weight = 1000.0;
    options.bone_estimator.symmetry_weight = 3000.0;
    options.bone_estimator.prior_sample_sigma_m = 0.07;
    // Samples are gated (±gate_m) once a bone has 10 of them; the running mean
    // keeps converging for the whole session.
    options.bone_estimator.window_frames = 10;
    options.bone_estimator.after_calibration =
        optimise::BoneLengthEstimator::AfterCalibration::kRunningMean;
    // The projection's fast path: one Gauss–Newton step, then Newton steps
    // onto the bone lengths (bone_projection.h, kFeasible); as accurate as the
    // exact projection at filter-level noise (docs/methods.md) at a fraction of
    // the cost. The exact SQP runs only when that fails.
    options.projection.fast_restoration = true;
    options.projection.fast_iterations = 8;
    options.projection.tolerance_m = 1e-5;
    // Far from the bone lengths (the frames right after they become known)
    // the fast path may stop short; its iterate is kept when within 5 cm,
    // and the feedback brings the next frames closer.
    options.projection.accept_fast_result = true;
    options.projection.accept_violation_m = 0.05;
  }
  if (choice.method == Method::kTobitUniformDe) {
    options.evolution.bounds_handling = optimise::BoundsHandling::kRedrawUniform;
  }
  return options;
}

}  // namespace mocap::pipeline
