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
#include "core/pipeline/refiner.h"
#include "core/pipeline/refiner_state.h"

namespace mocap::pipeline {
namespace {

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

class Writer {
 public:
  void U8(uint8_t value) { out_.push_back(static_cast<char>(value)); }
  void Bool(bool value) { U8(value ? 1 : 0); }
  void U32(uint32_t value) {
    for (int i = 0; i < 4; ++i) U8(static_cast<uint8_t>(value >> (8 * i)));
  }
  void U64(uint64_t value) {
    for (int i = 0; i < 8; ++i) U8(static_cast<uint8_t>(value >> (8 * i)));
  }
  void I32(int32_t value) { U32(static_cast<uint32_t>(value)); }
  void I64(int64_t value) { U64(static_cast<uint64_t>(value)); }
  void F64(double value) {
    uint64_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    U64(bits);
  }
  void Str(absl::string_view value) {
    U32(static_cast<uint32_t>(value.size()));
    out_.append(value.data(), value.size());
  }
  template <typename Derived>
  void Dense(const Eigen::DenseBase<Derived>& m) {
    U32(static_cast<uint32_t>(m.size()));
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) F64(m(r, c));
    }
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

// Reads from the front; the first failure sticks, every later read fails.
class Reader {
 public:
  explicit Reader(absl::string_view bytes) : bytes_(bytes) {}
  bool ok() const { return ok_; }
  bool empty() const { return bytes_.empty(); }
  void Fail() { ok_ = false; }

  uint64_t Unsigned(int width) {
    if (!ok_ || bytes_.size() < static_cast<size_t>(width)) {
      ok_ = false;
      return 0;
    }
    uint64_t value = 0;
    for (int i = 0; i < width; ++i) {
      value |= static_cast<uint64_t>(static_cast<unsigned char>(bytes_[i])) << (8 * i);
    }
    bytes_.remove_prefix(width);
    return value;
  }
  uint32_t U32() { return static_cast<uint32_t>(Unsigned(4)); }
  uint64_t U64() { return Unsigned(8); }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  int64_t I64() { return static_cast<int64_t>(U64()); }
  bool Bool() {
    const uint64_t value = Unsigned(1);
    if (value > 1) ok_ = false;
    return value == 1;
  }
  double F64() {
    const uint64_t bits = U64();
    double value = 0.0;
    std::memcpy(&value, &bits, sizeof value);
    return value;
  }
  // An int in [lower, upper].
  int Int(int64_t lower, int64_t upper) {
    const int32_t value = I32();
    if (value < lower || value > upper) ok_ = false;
    return ok_ ? value : 0;
  }
  // A count that must equal expected.
  bool Count(size_t expected) {
    if (U32() != expected) ok_ = false;
    return ok_;
  }
  template <typename Derived>
  void Dense(Eigen::DenseBase<Derived>& m) {
    if (!Count(static_cast<size_t>(m.size()))) return;
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) m(r, c) = F64();
    }
  }
  template <typename Derived>
  void Dense(Eigen::DenseBase<Derived>&& m) {
    Dense(m);
  }

 private:
  absl::string_view bytes_;
  bool ok_ = true;
};

// --- the binding: skeleton and options --------------------------------------

void BindSkeleton(const skeleton::Skeleton& skeleton, Writer& w) {
  w.Str(skeleton.name());
  w.U32(static_cast<uint32_t>(skeleton.joint_count()));
  for (const std::string& joint : skeleton.joint_names()) w.Str(joint);
  for (int parent : skeleton.parents()) w.I32(parent);
  w.U32(static_cast<uint32_t>(skeleton.bone_count()));
  for (const skeleton::Bone& bone : skeleton.bones()) {
    w.I32(bone.parent);
    w.I32(bone.child);
    w.Str(bone.name);
  }
  w.U32(static_cast<uint32_t>(skeleton.angles().size()));
  for (const skeleton::AngleDefinition& angle : skeleton.angles()) {
    w.Str(angle.name);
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
void BindOptions(const Options& o, Writer& w) {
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
  // The learned measurement noise, bound only when on, so the bindings of
  // sessions without it are what they were before it existed.
  if (f.adaptive_noise.measurement) {
    w.Bool(true);
    w.F64(f.adaptive_noise.window_s);
    w.F64(f.adaptive_noise.prior_samples);
    w.F64(f.adaptive_noise.min_sigma_m);
    w.F64(f.adaptive_noise.max_sigma_m);
    w.F64(f.adaptive_noise.start_sigma_m);
  }
  if (o.smoothing_adaptive_noise) w.Bool(true);
}

uint64_t Binding(const skeleton::Skeleton& skeleton, const Options& options) {
  Writer w;
  BindSkeleton(skeleton, w);
  BindOptions(options, w);
  return Fnv1a(w.bytes());
}

// --- the payload ------------------------------------------------------------

void PutAxis(const filters::AxisState& axis, Writer& w) {
  w.F64(axis.x[0]);
  w.F64(axis.x[1]);
  w.F64(axis.P(0, 0));
  w.F64(axis.P(0, 1));
  w.F64(axis.P(1, 0));
  w.F64(axis.P(1, 1));
}

void GetAxis(Reader& r, filters::AxisState& axis) {
  axis.x[0] = r.F64();
  axis.x[1] = r.F64();
  axis.P(0, 0) = r.F64();
  axis.P(0, 1) = r.F64();
  axis.P(1, 0) = r.F64();
  axis.P(1, 1) = r.F64();
}

void PutAxes(const std::vector<filters::AxisState>& axes, Writer& w) {
  w.U32(static_cast<uint32_t>(axes.size()));
  for (const filters::AxisState& axis : axes) PutAxis(axis, w);
}

void GetAxes(Reader& r, std::vector<filters::AxisState>& axes) {
  if (!r.Count(axes.size())) return;
  for (filters::AxisState& axis : axes) GetAxis(r, axis);
}

void PutMatrices2(const std::vector<Eigen::Matrix2d>& matrices, Writer& w) {
  w.U32(static_cast<uint32_t>(matrices.size()));
  for (const Eigen::Matrix2d& m : matrices) w.Dense(m);
}

void GetMatrices2(Reader& r, std::vector<Eigen::Matrix2d>& matrices) {
  if (!r.Count(matrices.size())) return;
  for (Eigen::Matrix2d& m : matrices) r.Dense(m);
}

void PutChars(const std::vector<char>& flags, Writer& w) {
  w.U32(static_cast<uint32_t>(flags.size()));
  for (char flag : flags) w.Bool(flag != 0);
}

void GetChars(Reader& r, std::vector<char>& flags) {
  if (!r.Count(flags.size())) return;
  for (char& flag : flags) flag = r.Bool() ? 1 : 0;
}

void PutI64s(const std::vector<int64_t>& values, Writer& w) {
  w.U32(static_cast<uint32_t>(values.size()));
  for (int64_t value : values) w.I64(value);
}

void GetI64s(Reader& r, std::vector<int64_t>& values, int64_t lower) {
  if (!r.Count(values.size())) return;
  for (int64_t& value : values) {
    value = r.I64();
    if (value < lower) r.Fail();
  }
}

void PutCounters(const filters::JointCounters& c, Writer& w) {
  w.I64(c.missing);
  w.I64(c.coasting);
  w.I64(c.reinitialised);
  w.I64(c.censored);
}

void GetCounters(Reader& r, filters::JointCounters& c) {
  c.missing = r.I64();
  c.coasting = r.I64();
  c.reinitialised = r.I64();
  c.censored = r.I64();
}

void PutBank(const filters::BankState& bank, Writer& w) {
  w.U32(static_cast<uint32_t>(bank.joints.size()));
  for (const filters::JointState& joint : bank.joints) {
    w.Bool(joint.initialized);
    w.Bool(joint.restarted);
    for (const filters::AxisState& axis : joint.axes) PutAxis(axis, w);
    w.Dense(joint.band_lower_m);
    w.Dense(joint.band_upper_m);
    w.I32(joint.velocity_window_count);
    w.I32(joint.velocity_window_next);
    w.I32(joint.consecutive_coasting_frames);
    PutCounters(joint.counters, w);
  }
  w.U32(static_cast<uint32_t>(bank.velocity_window_mps.size()));
  for (const Eigen::Vector3d& v : bank.velocity_window_mps) w.Dense(v);
  w.Bool(bank.has_previous_frame);
  w.I64(bank.previous_capture_time_us);
  w.I64(bank.frame_count);
  w.F64(bank.last_dt_s);
  w.Dense(bank.last_transition);
  w.Dense(bank.last_process_noise);
}

void GetBank(Reader& r, filters::BankState& bank) {
  if (!r.Count(bank.joints.size())) return;
  const size_t joints = bank.joints.size();
  const int window = joints == 0 ? 0 : static_cast<int>(bank.velocity_window_mps.size() / joints);
  for (filters::JointState& joint : bank.joints) {
    joint.initialized = r.Bool();
    joint.restarted = r.Bool();
    for (filters::AxisState& axis : joint.axes) GetAxis(r, axis);
    r.Dense(joint.band_lower_m);
    r.Dense(joint.band_upper_m);
    joint.velocity_window_count = r.Int(0, window);
    joint.velocity_window_next = r.Int(0, window > 0 ? window - 1 : 0);
    joint.consecutive_coasting_frames = r.Int(0, std::numeric_limits<int32_t>::max());
    GetCounters(r, joint.counters);
  }
  if (!r.Count(bank.velocity_window_mps.size())) return;
  for (Eigen::Vector3d& v : bank.velocity_window_mps) r.Dense(v);
  bank.has_previous_frame = r.Bool();
  bank.previous_capture_time_us = r.I64();
  bank.frame_count = r.I64();
  if (bank.frame_count < 0) r.Fail();
  bank.last_dt_s = r.F64();
  r.Dense(bank.last_transition);
  r.Dense(bank.last_process_noise);
}

// Each joint's learned measurement noise (only when the bank learns it).
void PutNoise(const filters::BankState& bank, Writer& w) {
  w.U32(static_cast<uint32_t>(bank.joints.size()));
  for (const filters::JointState& joint : bank.joints) {
    w.Dense(joint.noise.variance_m2);
    w.Dense(joint.noise.recent_m);
    w.Dense(joint.noise.recent_dt_s);
    w.I32(joint.noise.recent_count);
    w.I64(joint.noise.samples);
  }
}

void GetNoise(Reader& r, filters::BankState& bank) {
  if (!r.Count(bank.joints.size())) return;
  for (filters::JointState& joint : bank.joints) {
    r.Dense(joint.noise.variance_m2);
    r.Dense(joint.noise.recent_m);
    r.Dense(joint.noise.recent_dt_s);
    joint.noise.recent_count = r.Int(0, 3);
    joint.noise.samples = r.I64();
    if (joint.noise.samples < 0) r.Fail();
  }
}

void PutLag(const filters::FixedLagState& lag, Writer& w) {
  PutAxes(lag.filtered, w);
  PutMatrices2(lag.transitions, w);
  PutMatrices2(lag.process_noises, w);
  PutChars(lag.initialized, w);
  PutChars(lag.restarted, w);
  PutI64s(lag.capture_time_us, w);
  w.I32(lag.count);
  w.I32(lag.newest);
  w.I64(lag.frames_pushed);
  w.Bool(lag.has_output);
  w.I64(lag.output_frame_index);
  w.I64(lag.output_capture_time_us);
  PutAxes(lag.output, w);
  PutChars(lag.output_initialized, w);
}

void GetLag(Reader& r, filters::FixedLagState& lag) {
  GetAxes(r, lag.filtered);
  GetMatrices2(r, lag.transitions);
  GetMatrices2(r, lag.process_noises);
  GetChars(r, lag.initialized);
  GetChars(r, lag.restarted);
  GetI64s(r, lag.capture_time_us, std::numeric_limits<int64_t>::min());
  const int slots = static_cast<int>(lag.capture_time_us.size());
  lag.count = r.Int(0, slots);
  lag.newest = r.Int(-1, slots - 1);
  lag.frames_pushed = r.I64();
  lag.has_output = r.Bool();
  lag.output_frame_index = r.I64();
  lag.output_capture_time_us = r.I64();
  if (lag.frames_pushed < 0 || lag.output_frame_index < 0 || lag.count > lag.frames_pushed ||
      (lag.count > 0) != (lag.newest >= 0)) {
    r.Fail();
  }
  GetAxes(r, lag.output);
  GetChars(r, lag.output_initialized);
}

void PutEstimator(const optimise::BoneLengthEstimator::State& e, Writer& w) {
  w.Dense(e.window_m);
  w.U32(static_cast<uint32_t>(e.count.size()));
  for (int count : e.count) w.I32(count);
  w.Dense(e.lengths_m);
  w.Dense(e.sum_squared_m2);
  PutI64s(e.sum_count, w);
  w.Dense(e.raw_moments);
}

void GetEstimator(Reader& r, optimise::BoneLengthEstimator::State& e) {
  r.Dense(e.window_m);
  if (!r.Count(e.count.size())) return;
  for (int& count : e.count) count = r.Int(0, e.window_m.rows());
  r.Dense(e.lengths_m);
  r.Dense(e.sum_squared_m2);
  GetI64s(r, e.sum_count, 0);
  r.Dense(e.raw_moments);
}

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

void PutReport(const FrameReport& report, Writer& w) {
  w.I32(report.missing_joints);
  w.I32(report.coasting_joints);
  w.I32(report.censored_axes);
  w.I32(report.optimiser_generations);
  w.I32(report.optimiser_evaluations);
  w.F64(report.bone_error_m);
}

void GetReport(Reader& r, FrameReport& report) {
  report.missing_joints = r.I32();
  report.coasting_joints = r.I32();
  report.censored_axes = r.I32();
  report.optimiser_generations = r.I32();
  report.optimiser_evaluations = r.I32();
  report.bone_error_m = r.F64();
}

}  // namespace

std::string Refiner::SerializeState() const {
  const State& s = *state_;
  Writer payload;
  PutBank(s.bank_state, payload);
  if (s.resolved.filter.adaptive_noise.measurement) PutNoise(s.bank_state, payload);
  payload.Bool(s.lag_frames > 0);
  if (s.lag_frames > 0) PutLag(s.lag_state, payload);
  PutEstimator(s.estimator.ExportState(), payload);
  payload.U32(static_cast<uint32_t>(s.one_euro_states.size()));
  for (const filters::OneEuroFilter::State& one : s.one_euro_states) {
    payload.Bool(one.initialized);
    payload.F64(one.value);
    payload.F64(one.derivative);
    payload.I64(one.time_us);
  }
  const std::vector<uint64_t> words = EngineWords(s.rng);
  payload.U32(static_cast<uint32_t>(words.size()));
  for (uint64_t word : words) payload.U64(word);
  payload.Dense(s.held_m);
  payload.Dense(s.estimate_m);
  payload.Dense(s.masked_m);
  payload.U32(static_cast<uint32_t>(s.covariances_m2.size()));
  for (const Eigen::Matrix3d& covariance : s.covariances_m2) payload.Dense(covariance);
  payload.Bool(s.has_previous_best);
  payload.Dense(s.previous_best);
  payload.Dense(s.previous_anchor_m);
  payload.Dense(s.lower_);
  payload.Dense(s.upper_);
  payload.U32(static_cast<uint32_t>(s.ring_sequence.size()));
  for (uint64_t sequence : s.ring_sequence) payload.U64(sequence);
  payload.U32(static_cast<uint32_t>(s.ring_report.size()));
  for (const FrameReport& report : s.ring_report) PutReport(report, payload);
  // One byte per joint and slot (a 5 s lag window holds 600 slots).
  payload.U32(static_cast<uint32_t>(s.ring_observed.size()));
  for (Eigen::Index i = 0; i < s.ring_observed.size(); ++i) {
    payload.Bool(s.ring_observed.data()[i] != 0.0);
  }
  payload.I64(s.frames_pushed);

  Writer out;
  out.bytes().assign(kMagic.data(), kMagic.size());
  out.U32(kStateVersion);
  out.U64(Binding(s.skeleton, s.resolved));
  out.U32(static_cast<uint32_t>(payload.bytes().size()));
  out.bytes() += payload.bytes();
  out.U64(Fnv1a(out.bytes()));
  return std::move(out.bytes());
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
  Reader tail(state.substr(state.size() - 8));
  if (Fnv1a(body) != tail.U64()) return refuse("checksum mismatch (corrupted)");
  Reader header(body.substr(kMagic.size()));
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

  Reader r(body.substr(kHeader));
  GetBank(r, s.bank_state);
  const filters::AdaptiveNoiseOptions& adaptive = s.resolved.filter.adaptive_noise;
  if (adaptive.measurement) GetNoise(r, s.bank_state);
  if (r.Bool() != (s.lag_frames > 0)) r.Fail();
  if (r.ok() && s.lag_frames > 0) GetLag(r, s.lag_state);
  optimise::BoneLengthEstimator::State estimator = s.estimator.ExportState();
  GetEstimator(r, estimator);
  if (r.Count(s.one_euro_states.size())) {
    for (filters::OneEuroFilter::State& one : s.one_euro_states) {
      one.initialized = r.Bool();
      one.value = r.F64();
      one.derivative = r.F64();
      one.time_us = r.I64();
    }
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
    for (FrameReport& report : s.ring_report) GetReport(r, report);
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
