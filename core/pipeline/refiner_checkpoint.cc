// Refiner::SerializeState and Refiner::Restore: the session checkpoint.
//
// Byte format (integers little-endian, doubles as their IEEE-754 bits):
//
//   "MRRS" | u32 version | u64 binding | u32 payload bytes | payload | u64 checksum
//
//   binding  = FNV-1a-64 of the skeleton (name, joints, parents, bones, angle
//              definitions) and every bound field of the Options the Refiner
//              runs with (Refiner::State::resolved: as passed, with the filter
//              bank's method, rate, smoothing q and rate-scaled q resolved),
//              in the order of Options::VisitFields and the nested structs'
//              own (FieldRole::kUnbound marks the few left out, each saying
//              why): a checkpoint restores only into the same session set-up.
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
#include <type_traits>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/base/byte_codec.h"
#include "core/base/field_visitor.h"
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
// estimator its raw moments (range guard). 3: the binding covers
// filter.missing_velocity_decay_s and the bone estimator's range guard (its
// floor too), which format 2 left out; the bytes are format 2's.
constexpr uint32_t kStateVersion = 3;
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

// Writes every bound field of an Options struct as it comes from its
// VisitFields (core/base/field_visitor.h), nested structs in place: ints and
// enums as i32, doubles as f64, bools as one byte, u64 as itself, vectors and
// Eigen vectors as a count and their elements. A field added to an Options
// struct is added to its VisitFields beside it, and so to the binding.
class BindingWriter {
 public:
  explicit BindingWriter(ByteWriter& out) : out_(out) {}

  template <typename T>
  void operator()(const char* /*name*/, T& field, base::FieldRole role = base::FieldRole::kBound) {
    if (role == base::FieldRole::kBound) Put(field);
  }

 private:
  template <typename T>
  void Put(T& field) {
    if constexpr (base::HasVisitFields<T>::value) {
      field.VisitFields(*this);
    } else if constexpr (std::is_enum_v<T>) {
      out_.I32(static_cast<int32_t>(field));
    } else if constexpr (std::is_same_v<T, bool>) {
      out_.Bool(field);
    } else if constexpr (std::is_same_v<T, int>) {
      out_.I32(field);
    } else if constexpr (std::is_same_v<T, uint64_t>) {
      out_.U64(field);
    } else if constexpr (std::is_same_v<T, double>) {
      out_.F64(field);
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      out_.Count(field.size());
      for (double value : field) out_.F64(value);
    } else {
      static_assert(std::is_base_of_v<Eigen::DenseBase<T>, T>, "a field type the binding lacks");
      out_.Dense(field);
    }
  }

  ByteWriter& out_;
};

// Every bound field of Options, nested ones included (Options::VisitFields).
void BindOptions(const Options& options, ByteWriter& w) {
  Options copy = options;  // VisitFields is not const
  BindingWriter binder(w);
  copy.VisitFields(binder);
  // The learned measurement noise and its use when smoothing, bound only
  // when on (after every other field), so the bindings of sessions without
  // them are what they were before they existed.
  if (copy.filter.adaptive_noise.measurement) copy.filter.adaptive_noise.VisitFields(binder);
  if (copy.smoothing_adaptive_noise) w.Bool(true);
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
  if (s.resolved.filter.adaptive_noise.measurement) {  // only then: bytes as before without it
    payload.Count(s.bank_state.joints.size());
    for (const filters::JointState& joint : s.bank_state.joints) Encode(joint.noise, payload);
  }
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
  const filters::AdaptiveNoiseOptions& adaptive = s.resolved.filter.adaptive_noise;
  if (adaptive.measurement && r.Count(s.bank_state.joints.size())) {
    for (filters::JointState& joint : s.bank_state.joints) Decode(r, joint.noise);
  }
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
  if (adaptive.measurement) {
    // σ̂ within the estimator's bounds (a tolerance for rounding), its recent
    // measurements and steps as a session could have made them.
    const double low = adaptive.min_sigma_m * adaptive.min_sigma_m * (1.0 - 1e-9);
    const double high = adaptive.max_sigma_m * adaptive.max_sigma_m * (1.0 + 1e-9);
    for (const filters::JointState& joint : s.bank_state.joints) {
      const filters::NoiseEstimate& noise = joint.noise;
      if (!(noise.variance_m2.minCoeff() >= low) || !(noise.variance_m2.maxCoeff() <= high) ||
          !noise.recent_m.allFinite() || !(noise.recent_m.cwiseAbs().maxCoeff() <= limit_m) ||
          !noise.recent_dt_s.allFinite() || !(noise.recent_dt_s.minCoeff() >= 0.0)) {
        return refuse("a learned measurement noise is not finite or out of range");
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
