// Refiner::SerializeState and Refiner::Restore: the session checkpoint.
//
// Byte format (integers little-endian, doubles as their IEEE-754 bits):
//
//   "MRRS" | u32 version | u64 binding | u32 payload bytes | payload | u64 checksum
//
//   binding  = FNV-1a-64 of the skeleton (name, joints, parents, bones, angle
//              definitions) and every field of the Options the Refiner runs
//              with (Refiner::State::resolved: as passed, with the filter
//              bank's method, rate, smoothing q and rate-scaled q resolved): a checkpoint
//              restores only into the same session set-up.
//   checksum = FNV-1a-64 of every byte before it. One FNV-1a step,
//              h ← (h ⊕ b)·p mod 2⁶⁴ with p odd, is a bijection of h for each
//              byte b, so changing any single byte changes the checksum.
//   payload  = the mutable session state in a fixed order (below); every array
//              is a u32 element count and the elements, and each count must
//              equal what Create makes for the same skeleton and options.
//
// The bytes are those of core/base/byte_codec.h; each state type writes and
// checks its own (filters::BankState, FixedLagState and OneEuroFilter::State
// in core/filters/filter_state_codec.h, BoneLengthEstimator::State in
// core/optimise/bone_length_estimator_codec.h, FrameReport in
// frame_report_codec.h). This file holds what is the Refiner's own: the order,
// the envelope and binding, the random engine, the working buffers, and the
// checks of values a session could have made.
//
// Restore trusts nothing: magic, checksum, version, binding, every count and
// every index-like integer are checked before the state is used.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/base/byte_codec.h"
#include "core/filters/filter_state_codec.h"
#include "core/optimise/bone_length_estimator_codec.h"
#include "core/pipeline/frame_report_codec.h"
#include "core/pipeline/refiner.h"
#include "core/pipeline/refiner_state.h"

namespace mocap::pipeline {
namespace {

using base::ByteReader;
using base::ByteWriter;

constexpr absl::string_view kMagic = "MRRS";
// 2: the lag ring keeps which joints each held frame measured; the bone-length
// estimator its raw moments (range guard).
constexpr uint32_t kStateVersion = 2;
constexpr uint64_t kFnvOffset = 0xcbf29ce484222325ULL;
constexpr uint64_t kFnvPrime = 0x100000001b3ULL;

uint64_t Fnv1a(absl::string_view bytes, uint64_t hash = kFnvOffset) {
  for (char c : bytes) {
    hash ^= static_cast<unsigned char>(c);
    hash *= kFnvPrime;
  }
  return hash;
}

// --- the binding: skeleton and options --------------------------------------

void BindSkeleton(const skeleton::Skeleton& skeleton, ByteWriter& w) {
  w.String(skeleton.name());
  w.U32(static_cast<uint32_t>(skeleton.joint_count()));
  for (const std::string& joint : skeleton.joint_names()) w.String(joint);
  for (int parent : skeleton.parents()) w.I32(parent);
  w.U32(static_cast<uint32_t>(skeleton.bone_count()));
  for (const skeleton::Bone& bone : skeleton.bones()) {
    w.I32(bone.parent);
    w.I32(bone.child);
    w.String(bone.name);
  }
  w.U32(static_cast<uint32_t>(skeleton.angles().size()));
  for (const skeleton::AngleDefinition& angle : skeleton.angles()) {
    w.String(angle.name);
    w.I32(static_cast<int32_t>(angle.kind));
    w.I32(static_cast<int32_t>(angle.side));
    for (int joint : {angle.left_hip, angle.right_hip, angle.spine, angle.proximal, angle.middle,
                      angle.distal}) {
      w.I32(joint);
    }
  }
}

// Every field of Options, nested ones included. A field added to Options must
// be added here, or checkpoints of sessions differing only in it would be
// accepted by one another.
void BindOptions(const Options& o, ByteWriter& w) {
  w.I32(static_cast<int32_t>(o.method));
  w.I32(static_cast<int32_t>(o.bone_lengths));
  w.U32(static_cast<uint32_t>(o.reference_bone_lengths_m.size()));
  for (double length : o.reference_bone_lengths_m) w.F64(length);
  w.U64(o.seed);
  w.F64(o.nominal_rate_hz);
  w.I32(o.lag_ms);

  const filters::FilterBank::Options& f = o.filter;
  w.I32(static_cast<int32_t>(f.method));
  w.F64(f.model.process_noise);
  w.I32(static_cast<int32_t>(f.model.process_noise_form));
  w.F64(f.model.nominal_rate_hz);
  w.F64(f.model.initial_velocity_sigma_mps);
  w.Dense(f.measurement_noise.variances_m2);
  w.I32(f.velocity_window_frames);
  w.F64(f.band_margin_sigmas);
  w.F64(f.unscented.alpha);
  w.F64(f.unscented.beta);
  w.F64(f.unscented.kappa);
  w.F64(f.tobit.min_uncensored_probability);
  w.F64(f.tobit.max_abs_z);
  w.I32(f.reinitialise_after_coasting_frames);
  w.F64(f.missing_confidence_threshold);
  w.F64(f.max_abs_coordinate_m);

  const optimise::BoneLengthEstimator::Options& b = o.bone_estimator;
  w.I32(b.window_frames);
  w.F64(b.window_s);
  w.I32(static_cast<int32_t>(b.after_calibration));
  w.F64(b.tracking_step_m);
  w.F64(b.gate_m);
  w.F64(b.prior_weight);
  w.F64(b.symmetry_weight);
  w.F64(b.prior_sample_sigma_m);

  const optimise::DifferentialEvolution::Options& e = o.evolution;
  w.I32(e.population_size);
  w.F64(e.scale_factor);
  w.F64(e.crossover_rate);
  w.I32(e.max_generations);
  w.F64(e.stall_tolerance);
  w.I32(e.stall_generations);
  w.F64(e.objective_target);
  w.I32(static_cast<int32_t>(e.bounds_handling));

  const optimise::BoneProjection::Options& p = o.projection;
  w.I32(static_cast<int32_t>(p.weighting));
  w.F64(p.tolerance_m);
  w.I32(p.max_iterations);
  w.I32(p.fast_iterations);
  w.Bool(p.accept_fast_result);
  w.F64(p.accept_violation_m);
  w.Bool(p.fast_restoration);
  w.Bool(p.compute_constrained_covariance);

  w.Dense(o.angles.up);
  w.I32(static_cast<int32_t>(o.angles.abduction));
  w.F64(o.one_euro.min_cutoff_hz);
  w.F64(o.one_euro.beta);
  w.F64(o.one_euro.derivative_cutoff_hz);
  w.F64(o.one_euro.nominal_rate_hz);

  w.F64(o.plus_de_reference_speed_mps);
  w.F64(o.plus_de_min_weight);
  w.F64(o.plus_de_max_weight);
  w.F64(o.uniform_box_sigmas);
  w.F64(o.objective.data_weight_m);
  w.Bool(o.projection_feedback);
  w.Bool(o.debias_bone_lengths);
  w.F64(o.bone_debias_fraction);
  w.F64(o.smoothing_process_noise);
  // process_noise_rate_hz is bound through the q it gives: the resolved
  // options bound here hold the scaled filter.model.process_noise, so sessions
  // that run the same filter (at the tuning rate, with or without it) accept
  // each other's checkpoints.
  w.I32(static_cast<int32_t>(o.default_filter));
}

uint64_t Binding(const skeleton::Skeleton& skeleton, const Options& options) {
  ByteWriter w;
  BindSkeleton(skeleton, w);
  BindOptions(options, w);
  return Fnv1a(w.bytes());
}

// --- the payload ------------------------------------------------------------

// The engine's words as its own stream form writes them, stored as binary.
std::vector<uint64_t> EngineWords(const std::mt19937_64& rng) {
  std::ostringstream text;
  text << rng;
  std::istringstream in(text.str());
  std::vector<uint64_t> words;
  for (uint64_t word = 0; in >> word;) words.push_back(word);
  return words;
}

bool SetEngineWords(const std::vector<uint64_t>& words, std::mt19937_64& rng) {
  std::ostringstream text;
  for (size_t i = 0; i < words.size(); ++i) text << (i > 0 ? " " : "") << words[i];
  std::istringstream in(text.str());
  std::mt19937_64 parsed;
  in >> parsed;
  if (in.fail()) return false;
  rng = parsed;
  return true;
}

}  // namespace

std::string Refiner::SerializeState() const {
  const State& s = *state_;
  ByteWriter payload;
  Encode(s.bank_state, payload);
  payload.Bool(s.lag_frames > 0);
  if (s.lag_frames > 0) Encode(s.lag_state, payload);
  Encode(s.estimator.ExportState(), payload);
  payload.Count(s.one_euro_states.size());
  for (const filters::OneEuroFilter::State& one : s.one_euro_states) Encode(one, payload);
  const std::vector<uint64_t> words = EngineWords(s.rng);
  payload.Count(words.size());
  for (uint64_t word : words) payload.U64(word);
  payload.Dense(s.held_m);
  payload.Dense(s.estimate_m);
  payload.Dense(s.masked_m);
  payload.Count(s.covariances_m2.size());
  for (const Eigen::Matrix3d& covariance : s.covariances_m2) payload.Dense(covariance);
  payload.Bool(s.has_previous_best);
  payload.Dense(s.previous_best);
  payload.Dense(s.previous_anchor_m);
  payload.Dense(s.lower_);
  payload.Dense(s.upper_);
  payload.Count(s.ring_sequence.size());
  for (uint64_t sequence : s.ring_sequence) payload.U64(sequence);
  payload.Count(s.ring_report.size());
  for (const FrameReport& report : s.ring_report) Encode(report, payload);
  // One byte per joint and slot (a 5 s lag window holds 600 slots).
  payload.Count(static_cast<size_t>(s.ring_observed.size()));
  for (Eigen::Index i = 0; i < s.ring_observed.size(); ++i) {
    payload.Bool(s.ring_observed.data()[i] != 0.0);
  }
  payload.I64(s.frames_pushed);

  ByteWriter out;
  out.Raw(kMagic);
  out.U32(kStateVersion);
  out.U64(Binding(s.skeleton, s.resolved));
  out.Count(payload.bytes().size());
  out.Raw(payload.bytes());
  out.U64(Fnv1a(out.bytes()));
  return std::move(out).Release();
}

absl::StatusOr<Refiner> Refiner::Restore(skeleton::Skeleton skeleton, Options options,
                                         absl::string_view state) {
  auto refuse = [](absl::string_view why) {
    return absl::InvalidArgumentError(absl::StrCat("refiner checkpoint: ", why));
  };
  constexpr size_t kHeader = 4 + 4 + 8 + 4;
  if (state.size() < kHeader + 8 || state.substr(0, kMagic.size()) != kMagic) {
    return refuse("not a refiner checkpoint");
  }
  const absl::string_view body = state.substr(0, state.size() - 8);
  ByteReader tail(state.substr(state.size() - 8));
  if (Fnv1a(body) != tail.U64()) return refuse("checksum mismatch (corrupted)");
  ByteReader header(body.substr(kMagic.size()));
  const uint32_t version = header.U32();
  const uint64_t binding = header.U64();
  const uint32_t payload_size = header.U32();
  if (version != kStateVersion) {
    return refuse(absl::StrCat("format version ", version, "; this build reads ", kStateVersion));
  }
  if (payload_size != body.size() - kHeader) return refuse("payload size mismatch");

  absl::StatusOr<Refiner> refiner = Create(std::move(skeleton), std::move(options));
  if (!refiner.ok()) return refiner.status();
  State& s = *refiner->state_;
  if (binding != Binding(s.skeleton, s.resolved)) {
    return refuse("made for another skeleton, method or options");
  }

  // Each Decode checks its own counts and index ranges against the shapes
  // Create made; the reader's first failure sticks.
  ByteReader r(body.substr(kHeader));
  Decode(r, s.bank_state);
  if (r.Bool() != (s.lag_frames > 0)) r.Fail();
  if (r.ok() && s.lag_frames > 0) Decode(r, s.lag_state);
  optimise::BoneLengthEstimator::State estimator = s.estimator.ExportState();
  Decode(r, estimator);
  if (r.Count(s.one_euro_states.size())) {
    for (filters::OneEuroFilter::State& one : s.one_euro_states) Decode(r, one);
  }
  std::vector<uint64_t> words = EngineWords(s.rng);
  if (r.Count(words.size())) {
    for (uint64_t& word : words) word = r.U64();
  }
  r.Dense(s.held_m);
  r.Dense(s.estimate_m);
  r.Dense(s.masked_m);
  if (r.Count(s.covariances_m2.size())) {
    for (Eigen::Matrix3d& covariance : s.covariances_m2) r.Dense(covariance);
  }
  s.has_previous_best = r.Bool();
  r.Dense(s.previous_best);
  r.Dense(s.previous_anchor_m);
  r.Dense(s.lower_);
  r.Dense(s.upper_);
  if (r.Count(s.ring_sequence.size())) {
    for (uint64_t& sequence : s.ring_sequence) sequence = r.U64();
  }
  if (r.Count(s.ring_report.size())) {
    for (FrameReport& report : s.ring_report) Decode(r, report);
  }
  if (r.Count(static_cast<size_t>(s.ring_observed.size()))) {
    for (Eigen::Index i = 0; i < s.ring_observed.size(); ++i) {
      s.ring_observed.data()[i] = r.Bool() ? 1.0 : 0.0;
    }
  }
  s.frames_pushed = r.I64();
  if (s.frames_pushed < 0) r.Fail();
  if (!r.ok() || !r.empty()) return refuse("malformed payload");
  // Values a session could have made: finite filter states and covariances
  // within the bank's coordinate limit, bone lengths NaN (not yet) or in
  // [0, limit] (two joints within the coordinate limit are at most 2√3 times
  // it apart, below 10 times it). A forged state with NaN or ±1e308 would
  // otherwise refine to NaN.
  const double limit_m = s.resolved.filter.max_abs_coordinate_m * 10.0;
  for (const filters::JointState& joint : s.bank_state.joints) {
    if (!joint.initialized) continue;
    for (const filters::AxisState& axis : joint.axes) {
      if (!axis.x.allFinite() || !axis.P.allFinite() || std::abs(axis.x[0]) > limit_m ||
          !(axis.P(0, 0) >= 0.0) || !(axis.P(1, 1) >= 0.0)) {
        return refuse("a filter state is not finite or out of range");
      }
    }
  }
  for (const Eigen::Matrix3d& covariance : s.covariances_m2) {
    if (!covariance.allFinite()) return refuse("a covariance is not finite");
  }
  for (Eigen::Index m = 0; m < estimator.lengths_m.size(); ++m) {
    const double length = estimator.lengths_m[m];
    if (!std::isnan(length) && !(length >= 0.0 && length <= limit_m)) {
      return refuse("a bone length is out of range");
    }
  }
  if (!s.estimator.ImportState(estimator).ok()) return refuse("bone-length estimator state");
  if (!SetEngineWords(words, s.rng)) return refuse("random engine state");
  return refiner;
}

}  // namespace mocap::pipeline
