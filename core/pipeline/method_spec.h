// MethodSpec: what each streaming method is, as data. One row per Method
// says its names, its filter, its bone-length stage (none, a DE variant of
// the paper, or the covariance-weighted projection), whether it supports
// fixed-lag smoothing and what a frame costs; every rule about methods reads
// this table (the Refiner builds its stages from it, the names are parsed and
// printed from it, a server session takes its cost class from it, and
// DefaultOptions its tuned values).
//
//   const MethodSpec& spec = SpecOf(Method::kTobitGaussianDe);
//   // spec.filter == FilterKind::kTobit, spec.bone_stage == BoneStage::kGaussianDe,
//   // spec.supports_lag == false, spec.cost == CostClass::kOptimiser
//   absl::StatusOr<MethodChoice> choice = ParseMethodName("tkf_g-de_ref");  // from the names
//
// The table lives in method_spec.cc, in the order of Method (= the order of
// MethodNames()); docs/methods.md describes each row.
#ifndef MOCAP_CORE_PIPELINE_METHOD_SPEC_H_
#define MOCAP_CORE_PIPELINE_METHOD_SPEC_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/filters/filter_bank.h"

namespace mocap::pipeline {

enum class Method {
  kRaw,               // input passed through (missing joints hold their last value)
  kKalman,            // per-joint constant-velocity Kalman filter
  kExtendedKalman,    // EKF with the censoring as the nonlinearity (algorithms.md §2.1a)
  kUnscentedKalman,   // UKF, Merwe scaled sigma points through the censoring
  kTobit,             // Tobit Kalman filter (paper §3.2)
  kTobitPlusDe,       // TKF+DE: speed-weighted average of TKF and DE (paper §3.4)
  kTobitUniformDe,    // TKF_U-DE: DE population uniform in the TKF band (eq. 28)
  kTobitGaussianDe,   // TKF_G-DE: DE population from N(χ_j, P_j) (eq. 27)
  kDefault,           // the project's recommended causal method (docs/methods.md)
  kOneEuro,           // peer: One Euro filter per coordinate
  kKalmanProjection,  // peer: KF + bone-length projection with estimated lengths
};

// Where the reference bone lengths of the bone-length stage come from.
enum class BoneLengthSource {
  kFromFilter,  // estimated online from the filter output ("_tkf" in the tables)
  kFromRaw,     // estimated online from the raw input ("_raw")
  kGiven,       // given by the client ("_ref")
};

// The names used on the command line and in reports: "raw", "kf", "ekf",
// "ukf", "tkf", "tkf+de_raw", "tkf+de_tkf", "tkf+de_ref", "tkf_u-de_tkf",
// "tkf_u-de_ref", "tkf_g-de_tkf", "tkf_g-de_ref", "default", "one_euro",
// "kf+projection" (MethodNames(), in this order); our methods also take an
// explicit source ("default_ref", "kf+projection_raw"). INVALID_ARGUMENT
// listing them for anything else.
struct MethodChoice {
  Method method = Method::kDefault;
  BoneLengthSource bone_lengths = BoneLengthSource::kFromFilter;
};
absl::StatusOr<MethodChoice> ParseMethodName(absl::string_view name);
std::string MethodName(MethodChoice choice);
std::vector<std::string> MethodNames();

// The per-frame first stage: what turns the measurement into an estimate.
enum class FilterKind {
  kHold,             // none: the last valid input per joint (raw)
  kOneEuro,          // One Euro filter per coordinate, the last valid output held
  kKalman,           // the filter bank (filter_bank.h) running FilterMethod::kKalman
  kExtendedKalman,   //   ... kExtended
  kUnscentedKalman,  //   ... kUnscented
  kTobit,            //   ... kTobit
  kChosen,           //   ... Options::default_filter (`default`)
};

// The bone-length stage after the filter.
enum class BoneStage {
  kNone,
  kPlusDe,      // DE on the measurement, averaged with the TKF by speed (TKF+DE)
  kUniformDe,   // DE population uniform in the TKF band (TKF_U-DE, eq. 28)
  kGaussianDe,  // DE population from N(χ_j, P_j) (TKF_G-DE, eq. 27)
  kProjection,  // covariance-weighted projection onto the lengths (bone_projection.h)
};

// What a frame costs: a server session refines a cheap method's frames on
// the thread that read them (server/session_stream.h).
enum class CostClass {
  kCheap,      // tens of microseconds per frame
  kOptimiser,  // DE: milliseconds per frame
};

struct Options;  // refiner.h

struct MethodSpec {
  Method method;
  // The name, and the bone-length sources listed with it (a suffix each,
  // "_raw", "_tkf", "_ref", in this order; none: the name alone).
  const char* name;
  BoneLengthSource listed_sources[3];
  int listed_source_count;
  // The name alone means kFromFilter, and every suffix is accepted too.
  bool takes_any_suffix;
  FilterKind filter;
  BoneStage bone_stage;
  // The projected pose is fed back into the filter state when
  // Options::projection_feedback is set (causal only).
  bool feeds_back_projection;
  bool supports_lag;  // lag_ms > 0 allowed
  CostClass cost;
  // DefaultOptions gives it the whole-skeleton bone-length prior, debiased
  // lengths and the fast projection (our `default`); a sensor profile then
  // sets the prior's weight too.
  bool bone_prior;
  // The row's own tuned values (docs/methods.md), applied by DefaultOptions
  // after the ones every method shares.
  void (*tune)(Options& options);

  bool uses_filter_bank() const {
    return filter != FilterKind::kHold && filter != FilterKind::kOneEuro;
  }
  bool runs_de() const {
    return bone_stage == BoneStage::kPlusDe || bone_stage == BoneStage::kUniformDe ||
           bone_stage == BoneStage::kGaussianDe;
  }
  bool projects() const { return bone_stage == BoneStage::kProjection; }
  // The bone stage reads reference lengths: the source matters (and names
  // carry it); for the others it is irrelevant.
  bool uses_bone_lengths() const { return bone_stage != BoneStage::kNone; }
  // The filter bank's method; `chosen` is Options::default_filter, used by kChosen.
  filters::FilterMethod FilterMethodOf(filters::FilterMethod chosen) const;
};

// The row of `method`; nullptr for a value outside the enum.
const MethodSpec* FindMethodSpec(Method method);
// The row of a Method the caller knows to be valid (Options::Validate
// refuses the others); aborts otherwise.
const MethodSpec& SpecOf(Method method);
// Every row, in the order of Method.
const std::vector<MethodSpec>& MethodSpecs();

// Whether a method supports lag_ms > 0 (fixed-lag smoothing): SpecOf(method).supports_lag.
bool SupportsLag(Method method);

}  // namespace mocap::pipeline

#endif  // MOCAP_CORE_PIPELINE_METHOD_SPEC_H_
