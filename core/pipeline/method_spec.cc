// The method table (method_spec.h): each method's names, stages, lag
// support, cost class and tuned defaults, and the name functions that read it.
#include "core/pipeline/method_spec.h"

#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/base/check.h"
#include "core/pipeline/refiner.h"

namespace mocap::pipeline {
namespace {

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

// The rows' own tuned values (MethodSpec::tune); DefaultOptions sets the
// shared ones first (q = kTunedKalmanProcessNoise among them).
void TuneNothing(Options&) {}

void TuneExtended(Options& options) {
  options.filter.band_margin_sigmas = kTunedExtendedBandMargin;
}

void TuneTobit(Options& options) { options.filter.band_margin_sigmas = kTunedTobitBandMargin; }

void TuneUniformDe(Options& options) {
  TuneTobit(options);
  options.evolution.bounds_handling = optimise::BoundsHandling::kRedrawUniform;
}

void TuneProjectionPeer(Options& options) {
  options.filter.model.process_noise = kTunedProjectionPeerProcessNoise;
}

void TuneOneEuro(Options& options) {
  options.one_euro.min_cutoff_hz = kTunedOneEuroMinCutoffHz;
  options.one_euro.beta = kTunedOneEuroBeta;
}

void TuneDefault(Options& options) {
  options.filter.model.process_noise = kTunedDefaultProcessNoise;
  // Tuned at 30 Hz; at other rates q keeps its velocity diffusion per
  // second (refiner.h). At 120 Hz on the tuning clips (AWGN): q 119 as
  // is 63.9 % joint reduction, 400 68.0 %, 476 (= 119 · 4) 67.9 %, 1500 67.0 %.
  options.process_noise_rate_hz = 30.0;
  options.default_filter = filters::FilterMethod::kKalman;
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

using M = Method;
using B = BoneLengthSource;
using F = FilterKind;
using S = BoneStage;
using C = CostClass;
constexpr B kAny = B::kFromFilter;  // an unused listed_sources slot

// The table. Columns: method, name, listed sources (count), name alone =
// kFromFilter with any suffix, filter, bone stage, projection fed back, lag,
// cost, bone prior, tuned values.
const std::vector<MethodSpec>& Table() {
  // Two lines a row, the columns above.
  // clang-format off
  static const auto* const kTable = new std::vector<MethodSpec>{
      {M::kRaw, "raw", {kAny, kAny, kAny}, 0, false,
       F::kHold, S::kNone, false, false, C::kCheap, false, TuneNothing},
      {M::kKalman, "kf", {kAny, kAny, kAny}, 0, false,
       F::kKalman, S::kNone, false, true, C::kCheap, false, TuneNothing},
      {M::kExtendedKalman, "ekf", {kAny, kAny, kAny}, 0, false,
       F::kExtendedKalman, S::kNone, false, true, C::kCheap, false, TuneExtended},
      {M::kUnscentedKalman, "ukf", {kAny, kAny, kAny}, 0, false,
       F::kUnscentedKalman, S::kNone, false, true, C::kCheap, false, TuneExtended},
      {M::kTobit, "tkf", {kAny, kAny, kAny}, 0, false,
       F::kTobit, S::kNone, false, true, C::kCheap, false, TuneTobit},
      {M::kTobitPlusDe, "tkf+de", {B::kFromRaw, B::kFromFilter, B::kGiven}, 3, false,
       F::kTobit, S::kPlusDe, false, false, C::kOptimiser, false, TuneTobit},
      {M::kTobitUniformDe, "tkf_u-de", {B::kFromFilter, B::kGiven, kAny}, 2, false,
       F::kTobit, S::kUniformDe, false, false, C::kOptimiser, false, TuneUniformDe},
      {M::kTobitGaussianDe, "tkf_g-de", {B::kFromFilter, B::kGiven, kAny}, 2, false,
       F::kTobit, S::kGaussianDe, false, false, C::kOptimiser, false, TuneTobit},
      {M::kDefault, "default", {kAny, kAny, kAny}, 0, true,
       F::kChosen, S::kProjection, true, true, C::kCheap, true, TuneDefault},
      {M::kOneEuro, "one_euro", {kAny, kAny, kAny}, 0, false,
       F::kOneEuro, S::kNone, false, false, C::kCheap, false, TuneOneEuro},
      {M::kKalmanProjection, "kf+projection", {kAny, kAny, kAny}, 0, true,
       F::kKalman, S::kProjection, false, true, C::kCheap, false, TuneProjectionPeer},
  };
  // clang-format on
  return *kTable;
}

const char* SuffixOf(BoneLengthSource source) {
  switch (source) {
    case B::kFromRaw:
      return "_raw";
    case B::kGiven:
      return "_ref";
    case B::kFromFilter:
      break;
  }
  return "_tkf";
}

// The listed names of a row, with the choice each stands for.
std::vector<std::pair<std::string, MethodChoice>> ListedNames(const MethodSpec& spec) {
  if (spec.listed_source_count == 0) return {{spec.name, {spec.method, B::kFromFilter}}};
  std::vector<std::pair<std::string, MethodChoice>> names;
  for (int i = 0; i < spec.listed_source_count; ++i) {
    const BoneLengthSource source = spec.listed_sources[i];
    names.push_back({absl::StrCat(spec.name, SuffixOf(source)), {spec.method, source}});
  }
  return names;
}

}  // namespace

filters::FilterMethod MethodSpec::FilterMethodOf(filters::FilterMethod chosen) const {
  switch (filter) {
    case F::kChosen:
      return chosen;
    case F::kKalman:
      return filters::FilterMethod::kKalman;
    case F::kExtendedKalman:
      return filters::FilterMethod::kExtended;
    case F::kUnscentedKalman:
      return filters::FilterMethod::kUnscented;
    case F::kTobit:
    case F::kHold:     // no bank runs; its rule for missing joints is the Tobit bank's
    case F::kOneEuro:  // (every FilterMethod shares it)
      break;
  }
  return filters::FilterMethod::kTobit;
}

const std::vector<MethodSpec>& MethodSpecs() { return Table(); }

const MethodSpec* FindMethodSpec(Method method) {
  const size_t index = static_cast<size_t>(method);
  if (index >= Table().size()) return nullptr;
  return &Table()[index];
}

const MethodSpec& SpecOf(Method method) {
  const MethodSpec* spec = FindMethodSpec(method);
  MOCAP_CHECK_OK(spec != nullptr ? absl::OkStatus()
                                 : absl::InternalError(absl::StrCat("no MethodSpec for Method ",
                                                                    static_cast<int>(method))));
  return *spec;
}

bool SupportsLag(Method method) {
  const MethodSpec* spec = FindMethodSpec(method);
  return spec != nullptr && spec->supports_lag;
}

absl::StatusOr<MethodChoice> ParseMethodName(absl::string_view name) {
  for (const MethodSpec& spec : Table()) {
    for (const auto& [listed, choice] : ListedNames(spec)) {
      if (name == listed) return choice;
    }
  }
  // Our methods also take an explicit source: "default_ref", "kf+projection_raw".
  for (const MethodSpec& spec : Table()) {
    if (!spec.takes_any_suffix) continue;
    for (BoneLengthSource source : {B::kFromRaw, B::kFromFilter, B::kGiven}) {
      if (name == absl::StrCat(spec.name, SuffixOf(source)))
        return MethodChoice{spec.method, source};
    }
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown method '", name, "'; known: ", absl::StrJoin(MethodNames(), ", ")));
}

std::string MethodName(MethodChoice choice) {
  const MethodSpec* spec = FindMethodSpec(choice.method);
  if (spec == nullptr) return "unknown";
  const std::vector<std::pair<std::string, MethodChoice>> listed = ListedNames(*spec);
  for (const auto& [name, named] : listed) {
    if (named.bone_lengths == choice.bone_lengths || !spec->uses_bone_lengths()) return name;
  }
  // A source the row does not list: its first name with the source's suffix.
  return absl::StrCat(listed.front().first, SuffixOf(choice.bone_lengths));
}

std::vector<std::string> MethodNames() {
  std::vector<std::string> names;
  for (const MethodSpec& spec : Table()) {
    for (auto& [name, choice] : ListedNames(spec)) names.push_back(std::move(name));
  }
  return names;
}

Options DefaultOptions(MethodChoice choice) {
  Options options;
  options.method = choice.method;
  options.bone_lengths = choice.bone_lengths;
  options.filter.model.process_noise = kTunedKalmanProcessNoise;
  // Through a dropout the velocity decays (filter_bank.h): the paper does not
  // say what a filter does without a measurement, and coasting at the last
  // velocity for up to a second (the dmocap dropouts) flies far off.
  options.filter.missing_velocity_decay_s = kMissingVelocityDecayS;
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
  if (const MethodSpec* spec = FindMethodSpec(choice.method); spec != nullptr) spec->tune(options);
  return options;
}

}  // namespace mocap::pipeline
