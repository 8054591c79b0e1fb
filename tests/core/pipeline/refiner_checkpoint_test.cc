#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "core/motion/motion.h"
#include "core/noise/noise_model.h"
#include "core/pipeline/refiner.h"
#include "core/skeleton/builtin.h"
#include "core/synth/walk.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/codec_round_trip.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::pipeline {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;

// A 2 s noisy synthetic walk at 30 Hz with a few joints lost, so the
// missing-joint, coasting and calibration paths all run before and after
// the checkpoint.
motion::Recording MakeTake(const std::string& skeleton) {
  synth::WalkOptions walk;
  walk.skeleton = skeleton;
  walk.duration_s = 2.0;
  walk.rate_hz = 30.0;
  walk.seed = 5;
  noise::NoiseOptions noise;
  noise.model = noise::NoiseModel::kAwgn;
  motion::Recording take = *noise::Corrupt(*synth::Walk(walk), noise, 5);
  for (size_t k = 10; k < take.frames.size(); k += 13) take.frames[k].confidence[1] = 0.0;
  return take;
}

Options OptionsFor(const std::string& name, const motion::Recording& take, int lag_ms) {
  Options options = DefaultOptions(*ParseMethodName(name));
  options.nominal_rate_hz = take.nominal_rate_hz;
  options.lag_ms = lag_ms;
  if (options.bone_lengths == BoneLengthSource::kGiven) {
    const Eigen::VectorXd lengths = motion::BoneLengths(take.skeleton, take.frames[0].positions_m);
    options.reference_bone_lengths_m.assign(lengths.data(), lengths.data() + lengths.size());
  }
  return options;
}

// Bitwise equality of doubles (NaN equals NaN with the same bits).
bool SameBits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

void ExpectIdentical(const RefinedFrame& a, const RefinedFrame& b, const std::string& where) {
  EXPECT_EQ(a.sequence, b.sequence) << where;
  EXPECT_EQ(a.capture_time_us, b.capture_time_us) << where;
  EXPECT_TRUE(SameBits(a.positions_m, b.positions_m)) << where;
  EXPECT_TRUE(SameBits(a.position_sigma_m, b.position_sigma_m)) << where;
  EXPECT_TRUE(SameBits(a.bone_lengths_m, b.bone_lengths_m)) << where;
  EXPECT_TRUE(SameBits(a.angles_deg, b.angles_deg)) << where;
  EXPECT_EQ(a.report.missing_joints, b.report.missing_joints) << where;
  EXPECT_EQ(a.report.coasting_joints, b.report.coasting_joints) << where;
  EXPECT_EQ(a.report.censored_axes, b.report.censored_axes) << where;
  EXPECT_EQ(a.report.optimiser_generations, b.report.optimiser_generations) << where;
  EXPECT_EQ(a.report.optimiser_evaluations, b.report.optimiser_evaluations) << where;
  EXPECT_EQ(std::memcmp(&a.report.bone_error_m, &b.report.bone_error_m, sizeof(double)), 0)
      << where;
}

// Runs the take uninterrupted, and again with the refiner serialised and
// restored (into a fresh value) after frame `cut`; the outputs must agree bit
// for bit, Flush included.
void ExpectResumeIsSeamless(const motion::Recording& take, const Options& options, size_t cut,
                            const std::string& where) {
  absl::StatusOr<Refiner> whole = Refiner::Create(take.skeleton, options);
  ASSERT_THAT(whole, IsOk()) << where;
  std::vector<RefinedFrame> expected;
  for (size_t k = 0; k < take.frames.size(); ++k) {
    ASSERT_THAT(whole->Push(100 + k, take.frames[k], expected), IsOk()) << where;
  }
  whole->Flush(expected);

  std::vector<RefinedFrame> actual;
  std::string checkpoint;
  {
    absl::StatusOr<Refiner> first = Refiner::Create(take.skeleton, options);
    ASSERT_THAT(first, IsOk()) << where;
    for (size_t k = 0; k < cut; ++k) {
      ASSERT_THAT(first->Push(100 + k, take.frames[k], actual), IsOk()) << where;
    }
    checkpoint = first->SerializeState();
  }  // the first refiner is gone: only the bytes carry the session on
  absl::StatusOr<Refiner> resumed = Refiner::Restore(take.skeleton, options, checkpoint);
  ASSERT_THAT(resumed, IsOk()) << where;
  EXPECT_EQ(resumed->frames_pushed(), static_cast<int64_t>(cut)) << where;
  for (size_t k = cut; k < take.frames.size(); ++k) {
    ASSERT_THAT(resumed->Push(100 + k, take.frames[k], actual), IsOk()) << where;
  }
  resumed->Flush(actual);
  ASSERT_EQ(actual.size(), expected.size()) << where;
  for (size_t i = 0; i < expected.size(); ++i) {
    ExpectIdentical(actual[i], expected[i], where + " output " + std::to_string(i));
  }
}

TEST(RefinerCheckpoint, ResumedRefinerContinuesBitIdenticallyForEveryMethod) {
  const motion::Recording take = MakeTake("lower6");
  for (const std::string& name : MethodNames()) {
    const Method method = ParseMethodName(name)->method;
    std::vector<int> lags = {0};
    if (SupportsLag(method)) lags.push_back(200);  // 6 frames at 30 Hz
    for (int lag_ms : lags) {
      // Cut before the bone-length calibration window (30 frames) is full,
      // and after it.
      for (size_t cut : {size_t{3}, size_t{17}, size_t{41}}) {
        ExpectResumeIsSeamless(
            take, OptionsFor(name, take, lag_ms), cut,
            name + " lag " + std::to_string(lag_ms) + " cut " + std::to_string(cut));
      }
    }
  }
}

TEST(RefinerCheckpoint, ALearnedMeasurementNoiseResumesBitIdentically) {
  const motion::Recording take = MakeTake("lower6");
  for (const char* name : {"kf", "default", "tkf+de_raw"}) {
    for (int lag_ms : {0, 200}) {
      Options options = OptionsFor(name, take, lag_ms);
      options.filter.adaptive_noise.measurement = true;
      options.smoothing_adaptive_noise = true;
      if (lag_ms > 0 && !SupportsLag(options.method)) continue;
      for (size_t cut : {size_t{2}, size_t{17}, size_t{41}}) {
        ExpectResumeIsSeamless(take, options, cut,
                               std::string(name) + " learned noise lag " + std::to_string(lag_ms) +
                                   " cut " + std::to_string(cut));
      }
    }
  }
  // The learned noise is part of the set-up: a checkpoint of a session
  // without it is refused by one with it, and the other way round.
  Options fixed = OptionsFor("default", take, 0);
  Options learned = fixed;
  learned.filter.adaptive_noise.measurement = true;
  std::vector<RefinedFrame> out;
  for (const Options* from : {&fixed, &learned}) {
    absl::StatusOr<Refiner> refiner = Refiner::Create(take.skeleton, *from);
    ASSERT_THAT(refiner, IsOk());
    for (size_t k = 0; k < 20; ++k) ASSERT_THAT(refiner->Push(k + 1, take.frames[k], out), IsOk());
    const Options& other = from == &fixed ? learned : fixed;
    EXPECT_THAT(Refiner::Restore(take.skeleton, other, refiner->SerializeState()),
                StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("another")));
  }
}

TEST(RefinerCheckpoint, ResumesAFreshRefinerAndOneOnTheFullSkeleton) {
  const motion::Recording take = MakeTake("cmu21");
  ExpectResumeIsSeamless(take, OptionsFor("default", take, 0), 0, "cmu21 default cut 0");
  ExpectResumeIsSeamless(take, OptionsFor("tkf_g-de_tkf", take, 0), 35, "cmu21 tkf_g-de cut 35");
}

TEST(RefinerCheckpoint, ASkeletonOfHugeButValidCoordinatesResumes) {
  // Every coordinate within the bank's limit (±100 m), so a session takes
  // them and its estimator learns bone lengths of tens of metres; its own
  // checkpoint must resume (the request fuzzer found one refused for a bone
  // over 10 m, which would lose the session at failover).
  motion::Recording take = MakeTake("lower6");
  for (motion::Frame& frame : take.frames) frame.positions_m *= 60.0;
  ExpectResumeIsSeamless(take, OptionsFor("default", take, 0), 20, "lower6 × 60 default cut 20");
  absl::StatusOr<Refiner> refiner = Refiner::Create(take.skeleton, OptionsFor("default", take, 0));
  ASSERT_THAT(refiner, IsOk());
  std::vector<RefinedFrame> out;
  for (size_t k = 0; k < 20; ++k) ASSERT_THAT(refiner->Push(k, take.frames[k], out), IsOk());
  EXPECT_GT(refiner->reference_lengths_m().maxCoeff(), 10.0);  // the case the limit refused
}

TEST(RefinerCheckpoint, CheckpointOfAResumedRefinerIsTheSameBytes) {
  const motion::Recording take = MakeTake("lower6");
  const Options options = OptionsFor("default", take, 200);
  absl::StatusOr<Refiner> refiner = Refiner::Create(take.skeleton, options);
  std::vector<RefinedFrame> out;
  for (size_t k = 0; k < 20; ++k) ASSERT_THAT(refiner->Push(k + 1, take.frames[k], out), IsOk());
  const std::string bytes = refiner->SerializeState();
  absl::StatusOr<Refiner> resumed = Refiner::Restore(take.skeleton, options, bytes);
  ASSERT_THAT(resumed, IsOk());
  EXPECT_EQ(resumed->SerializeState(), bytes);
}

// A checkpoint with lag state and a calibrated bone-length estimator.
struct Sample {
  motion::Recording take;
  Options options;
  std::string bytes;
};

Sample MakeSample() {
  Sample sample{MakeTake("lower6"), {}, {}};
  sample.options = OptionsFor("default", sample.take, 200);
  absl::StatusOr<Refiner> refiner = Refiner::Create(sample.take.skeleton, sample.options);
  std::vector<RefinedFrame> out;
  for (size_t k = 0; k < 40; ++k) (void)refiner->Push(k + 1, sample.take.frames[k], out);
  sample.bytes = refiner->SerializeState();
  return sample;
}

TEST(RefinerCheckpoint, EverySingleByteCorruptionIsRefused) {
  const Sample sample = MakeSample();
  ASSERT_THAT(Refiner::Restore(sample.take.skeleton, sample.options, sample.bytes), IsOk());
  for (size_t i = 0; i < sample.bytes.size(); ++i) {
    // Two corruptions per byte: one bit (which bit varies with i) and all bits.
    for (unsigned mask : {1u << (i % 8), 0xFFu}) {
      std::string corrupted = sample.bytes;
      corrupted[i] = static_cast<char>(static_cast<unsigned char>(corrupted[i]) ^ mask);
      ASSERT_THAT(Refiner::Restore(sample.take.skeleton, sample.options, corrupted),
                  StatusIs(absl::StatusCode::kInvalidArgument, ::testing::_))
          << "byte " << i << " of " << sample.bytes.size() << " mask " << mask;
    }
  }
}

TEST(RefinerCheckpoint, TruncatedOrExtendedCheckpointsAreRefused) {
  const Sample sample = MakeSample();
  for (size_t size = 0; size < sample.bytes.size(); size += 1 + size / 8) {
    EXPECT_THAT(
        Refiner::Restore(sample.take.skeleton, sample.options, sample.bytes.substr(0, size)),
        StatusIs(absl::StatusCode::kInvalidArgument, ::testing::_))
        << size;
  }
  EXPECT_THAT(Refiner::Restore(sample.take.skeleton, sample.options, sample.bytes + '\0'),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::_));
  EXPECT_THAT(Refiner::Restore(sample.take.skeleton, sample.options, ""),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::_));
}

TEST(RefinerCheckpoint, ForeignCheckpointsAreRefused) {
  const Sample sample = MakeSample();
  auto refused = [&](const skeleton::Skeleton& skeleton, const Options& options) {
    return Refiner::Restore(skeleton, options, sample.bytes).status().code() ==
           absl::StatusCode::kInvalidArgument;
  };
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  EXPECT_TRUE(refused(cmu21, OptionsFor("default", sample.take, 200)));
  EXPECT_TRUE(refused(sample.take.skeleton, OptionsFor("tkf", sample.take, 200)));
  EXPECT_TRUE(refused(sample.take.skeleton, OptionsFor("default", sample.take, 0)));
  Options other = sample.options;
  other.seed += 1;
  EXPECT_TRUE(refused(sample.take.skeleton, other));
  other = sample.options;
  other.filter.model.process_noise *= 2.0;
  EXPECT_TRUE(refused(sample.take.skeleton, other));
  other = sample.options;
  other.projection.max_iterations += 1;
  EXPECT_TRUE(refused(sample.take.skeleton, other));
  other = sample.options;
  other.bone_estimator.window_frames += 1;
  EXPECT_TRUE(refused(sample.take.skeleton, other));
  // The control: the session's own set-up accepts it.
  EXPECT_FALSE(refused(sample.take.skeleton, sample.options));
}

// FNV-1a-64 written out again here from its definition (offset basis
// 0xcbf29ce484222325, prime 0x100000001b3), to forge valid checksums.
uint64_t Fnv1a(const std::string& bytes) {
  uint64_t hash = 0xcbf29ce484222325ULL;
  for (char c : bytes) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

std::string Reseal(std::string bytes) {
  bytes.resize(bytes.size() - 8);
  const uint64_t hash = Fnv1a(bytes);
  for (int i = 0; i < 8; ++i) bytes.push_back(static_cast<char>((hash >> (8 * i)) & 0xFF));
  return bytes;
}

TEST(RefinerCheckpoint, TooNewAndForgedCheckpointsAreRefusedEvenWithAValidChecksum) {
  const Sample sample = MakeSample();
  // Resealing the untouched bytes reproduces them: the test's FNV is the format's.
  ASSERT_EQ(Reseal(sample.bytes), sample.bytes);
  std::string newer = sample.bytes;
  newer[4] = static_cast<char>(newer[4] + 1);  // u32 version after "MRRS"
  EXPECT_THAT(Refiner::Restore(sample.take.skeleton, sample.options, Reseal(newer)),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("version")));
  std::string binding = sample.bytes;
  binding[8] = static_cast<char>(binding[8] ^ 1);  // u64 binding
  EXPECT_THAT(Refiner::Restore(sample.take.skeleton, sample.options, Reseal(binding)),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("another")));
  // The payload starts with the bank's joint count (u32 at byte 20): 6 joints.
  std::string forged = sample.bytes;
  ASSERT_EQ(forged[20], 6);
  forged[20] = 7;
  EXPECT_THAT(Refiner::Restore(sample.take.skeleton, sample.options, Reseal(forged)),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("malformed")));
  // Joint 0's velocity-window slot (after 2 flags, 3 axes of 6 doubles, 2
  // bands of 3 doubles and the window count) set to a slot that does not exist.
  forged = sample.bytes;
  const size_t next_slot = 20 + 4 + 2 + 3 * 6 * 8 + 2 * (4 + 3 * 8) + 4;
  forged[next_slot + 3] = 0x7F;
  EXPECT_THAT(Refiner::Restore(sample.take.skeleton, sample.options, Reseal(forged)),
              StatusIs(absl::StatusCode::kInvalidArgument, ::testing::_));
  // Joint 0's x-axis position (the first double after the joint count and
  // its 2 flags) forged to NaN and to 1e308: refused, not refined into NaN.
  for (const double value : {std::numeric_limits<double>::quiet_NaN(), 1e308}) {
    forged = sample.bytes;
    std::memcpy(&forged[20 + 4 + 2], &value, sizeof value);
    EXPECT_THAT(Refiner::Restore(sample.take.skeleton, sample.options, Reseal(forged)),
                StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("filter state")));
  }
  // A learned measurement noise forged to NaN or to 1e3 m² (beyond
  // max_sigma_m): refused. Its bytes are found by value (joint 2's x-axis σ̂²,
  // read from the refiner that wrote them).
  {
    Options learned = sample.options;
    learned.filter.adaptive_noise.measurement = true;
    learned.smoothing_adaptive_noise = true;  // the sample runs a lag window
    absl::StatusOr<Refiner> refiner = Refiner::Create(sample.take.skeleton, learned);
    ASSERT_THAT(refiner, IsOk());
    std::vector<RefinedFrame> out;
    for (size_t k = 0; k < 40; ++k) {
      ASSERT_THAT(refiner->Push(k + 1, sample.take.frames[k], out), IsOk());
    }
    const std::string bytes = refiner->SerializeState();
    const double variance = refiner->filter_state()->joints[2].noise.variance_m2[0];
    ASSERT_GT(refiner->filter_state()->joints[2].noise.samples, 0);
    const std::string pattern(reinterpret_cast<const char*>(&variance), sizeof variance);
    const size_t at = bytes.find(pattern);
    ASSERT_NE(at, std::string::npos);
    ASSERT_EQ(bytes.find(pattern, at + 1), std::string::npos);
    ASSERT_THAT(Refiner::Restore(sample.take.skeleton, learned, Reseal(bytes)), IsOk());
    for (const double value : {std::numeric_limits<double>::quiet_NaN(), 1e3}) {
      std::string noise = bytes;
      std::memcpy(&noise[at], &value, sizeof value);
      EXPECT_THAT(Refiner::Restore(sample.take.skeleton, learned, Reseal(noise)),
                  StatusIs(absl::StatusCode::kInvalidArgument,
                           ::testing::HasSubstr("learned measurement noise")));
    }
  }
  // Each byte anywhere replaced by random garbage, resealed: refused or, if
  // accepted, still runs (no crash, no out-of-range access under ASan).
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 300; ++trial) {
    std::string garbage = sample.bytes;
    const size_t at = 20 + rng() % (garbage.size() - 28);
    garbage[at] = static_cast<char>(rng() & 0xFF);
    absl::StatusOr<Refiner> restored =
        Refiner::Restore(sample.take.skeleton, sample.options, Reseal(garbage));
    if (!restored.ok()) continue;
    std::vector<RefinedFrame> out;
    for (size_t k = 40; k < 50; ++k) {
      EXPECT_THAT(restored->Push(k + 1, sample.take.frames[k], out), IsOk());
    }
    restored->Flush(out);
  }
}

// The Refiner's own checkpoint through the helper every state codec uses:
// restored, it serialises to the same bytes, and no prefix restores (the
// lag window and the calibrated estimator are in it: 40 frames, 200 ms lag).
TEST(RefinerCheckpoint, RoundTripsThroughTheCodecHelper) {
  const motion::Recording take = MakeTake("lower6");
  const Options options = OptionsFor("default", take, 200);
  absl::StatusOr<Refiner> refiner = Refiner::Create(take.skeleton, options);
  ASSERT_THAT(refiner, IsOk());
  std::vector<RefinedFrame> out;
  for (size_t k = 0; k < 40; ++k) ASSERT_THAT(refiner->Push(k + 1, take.frames[k], out), IsOk());
  const Refiner fresh = *Refiner::Create(take.skeleton, options);
  EXPECT_TRUE(testing::RoundTrips(
      *refiner, fresh, [](const Refiner& r) { return r.SerializeState(); },
      [&](absl::string_view bytes, Refiner& r) {
        absl::StatusOr<Refiner> back = Refiner::Restore(take.skeleton, options, bytes);
        if (!back.ok()) return false;
        r = *std::move(back);
        return true;
      }));
}

// The binding of checkpoint format 3, written out by hand: format 2's list
// (refiner_checkpoint.cc before the Options field visitors) with the three
// fields it missed in their visitors' places, and the learned measurement
// noise after everything, only when on. Frozen here: the visitors must give
// the same bytes, so the binding hash of a set-up never changes under a
// checkpoint of this format. A field made bound or unbound in a VisitFields
// changes it: that is a new format version.
class FormatThreeBinding {
 public:
  static uint64_t Of(const skeleton::Skeleton& skeleton, const Options& o) {
    FormatThreeBinding w;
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
    w.Vector3(f.measurement_noise.variances_m2);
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
    w.F64(f.missing_velocity_decay_s);
    const optimise::BoneLengthEstimator::Options& b = o.bone_estimator;
    w.I32(b.window_frames);
    w.F64(b.window_s);
    w.I32(static_cast<int32_t>(b.after_calibration));
    w.F64(b.tracking_step_m);
    w.F64(b.gate_m);
    w.F64(b.prior_weight);
    w.F64(b.symmetry_weight);
    w.F64(b.prior_sample_sigma_m);
    w.U8(b.range_guard);
    w.F64(b.range_guard_floor);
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
    w.U8(p.accept_fast_result);
    w.F64(p.accept_violation_m);
    w.U8(p.fast_restoration);
    w.U8(p.compute_constrained_covariance);
    w.Vector3(o.angles.up);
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
    w.U8(o.projection_feedback);
    w.U8(o.debias_bone_lengths);
    w.F64(o.bone_debias_fraction);
    w.F64(o.smoothing_process_noise);
    w.I32(static_cast<int32_t>(o.default_filter));
    if (f.adaptive_noise.measurement) {
      w.U8(1);
      w.F64(f.adaptive_noise.window_s);
      w.F64(f.adaptive_noise.prior_samples);
      w.F64(f.adaptive_noise.start_sigma_m);
      w.F64(f.adaptive_noise.min_sigma_m);
      w.F64(f.adaptive_noise.max_sigma_m);
    }
    if (o.smoothing_adaptive_noise) w.U8(1);
    return Fnv1a(w.bytes_);
  }

 private:
  void U8(uint8_t value) { bytes_.push_back(static_cast<char>(value)); }
  void U32(uint32_t value) {
    for (int i = 0; i < 4; ++i) U8(static_cast<uint8_t>(value >> (8 * i)));
  }
  void U64(uint64_t value) {
    for (int i = 0; i < 8; ++i) U8(static_cast<uint8_t>(value >> (8 * i)));
  }
  void I32(int32_t value) { U32(static_cast<uint32_t>(value)); }
  void F64(double value) {
    uint64_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    U64(bits);
  }
  void Str(const std::string& value) {
    U32(static_cast<uint32_t>(value.size()));
    bytes_ += value;
  }
  void Vector3(const Eigen::Vector3d& v) {
    U32(3);
    for (int i = 0; i < 3; ++i) F64(v[i]);
  }
  std::string bytes_;
};

// The u64 binding of a checkpoint (after "MRRS" and the u32 version).
uint64_t BindingOf(const std::string& checkpoint) {
  uint64_t binding = 0;
  for (int i = 0; i < 8; ++i) {
    binding |= static_cast<uint64_t>(static_cast<unsigned char>(checkpoint[8 + i])) << (8 * i);
  }
  return binding;
}

TEST(RefinerCheckpoint, TheBindingIsFormatThreesForEveryMethodAndChangedField) {
  const motion::Recording take = MakeTake("lower6");
  std::vector<Options> set_ups;
  for (const std::string& name : MethodNames()) set_ups.push_back(OptionsFor(name, take, 0));
  // One field of each nested struct and of each kind changed.
  Options changed = OptionsFor("default", take, 200);
  changed.seed = 0xFFFFFFFF00000002ull;
  changed.filter.tobit.max_abs_z = 7.5;
  changed.filter.measurement_noise = filters::MeasurementNoise::FromSigma(0.03);
  changed.bone_estimator.after_calibration =
      optimise::BoneLengthEstimator::AfterCalibration::kRunningMean;
  changed.evolution.stall_generations = 9;
  changed.projection.fast_restoration = !changed.projection.fast_restoration;
  changed.angles.up = Eigen::Vector3d::UnitZ();
  changed.one_euro.beta = 0.25;
  changed.objective.data_weight_m = 0.02;
  changed.debias_bone_lengths = !changed.debias_bone_lengths;
  changed.process_noise_rate_hz = 60.0;  // bound through the q it scales
  changed.filter.missing_velocity_decay_s = 0.25;
  changed.bone_estimator.range_guard = !changed.bone_estimator.range_guard;
  set_ups.push_back(changed);
  Options learned = OptionsFor("default", take, 200);  // the learned noise, also when smoothed
  learned.filter.adaptive_noise.measurement = true;
  learned.filter.adaptive_noise.start_sigma_m = 0.006;
  learned.smoothing_adaptive_noise = true;
  set_ups.push_back(learned);
  set_ups.push_back(OptionsFor("tkf+de_ref", take, 0));  // given lengths
  for (const Options& options : set_ups) {
    absl::StatusOr<Refiner> refiner = Refiner::Create(take.skeleton, options);
    ASSERT_THAT(refiner, IsOk());
    // The options the Refiner binds: as passed, with the filter's and the One
    // Euro filter's resolved (Refiner::State::resolved).
    Options resolved = refiner->options();
    resolved.filter = refiner->filter_options();
    resolved.one_euro.nominal_rate_hz = resolved.nominal_rate_hz;
    EXPECT_EQ(BindingOf(refiner->SerializeState()), FormatThreeBinding::Of(take.skeleton, resolved))
        << MethodName({options.method, options.bone_lengths}) << " lag " << options.lag_ms;
  }
}

}  // namespace
}  // namespace mocap::pipeline
