#include "core/noise/dmocap.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::noise {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

// J joints in a chain, all at the origin with full confidence, frame k at
// time_us(k). With a zero truth the output is the noise itself.
motion::Recording ZeroChain(int joint_count, int frame_count,
                            const std::function<int64_t(int)>& time_us) {
  std::vector<std::string> names;
  std::vector<int> parents;
  for (int j = 0; j < joint_count; ++j) {
    names.push_back("J" + std::to_string(j));
    parents.push_back(j - 1);
  }
  motion::Recording recording{
      *skeleton::Skeleton::Create("chain", names, parents), {}, 30.0, "test"};
  for (int k = 0; k < frame_count; ++k) {
    recording.frames.push_back(motion::Frame::Zero(joint_count, time_us(k)));
  }
  return recording;
}

motion::Recording ZeroChainAt30Hz(int joint_count, int frame_count) {
  return ZeroChain(joint_count, frame_count, [](int k) { return motion::UniformTimeUs(k, 30.0); });
}

// Everything switched off; each test turns on what it measures.
DmocapOptions Silent() {
  DmocapOptions options;
  options.jitter_sigma_m = 0.0;
  options.depth_jitter_sigma_m = 0.0;
  options.bias_sigma_m = 0.0;
  options.spike_fraction = 0.0;
  options.dropout_start_probability = 0.0;
  return options;
}

DmocapCorruption CorruptWithSeed(const motion::Recording& clean, const DmocapOptions& options,
                                 uint64_t seed) {
  std::mt19937_64 engine(seed);
  absl::StatusOr<DmocapCorruption> result = AddDmocap(clean, options, engine);
  EXPECT_THAT(result, IsOk());
  return result.ok() ? *std::move(result) : DmocapCorruption{};
}

// covered[k][j]: whether frame k of joint j lies inside one of the events.
std::vector<std::vector<bool>> Covered(const std::vector<NoiseEvent>& events, int frame_count,
                                       int joint_count) {
  std::vector<std::vector<bool>> covered(frame_count, std::vector<bool>(joint_count, false));
  for (const NoiseEvent& event : events) {
    for (int k = event.frame; k < std::min(frame_count, event.frame + event.length_frames); ++k) {
      EXPECT_FALSE(covered[k][event.joint]) << "events overlap at frame " << k;
      covered[k][event.joint] = true;
    }
  }
  return covered;
}

TEST(AddDmocap, JitterHasItsSigmaPerAxisAndMoreAlongDepth) {
  for (int depth_axis : {2, 0}) {
    DmocapOptions options = Silent();
    options.jitter_sigma_m = 0.015;
    options.depth_jitter_sigma_m = 0.025;
    options.depth_axis = depth_axis;
    const motion::Recording clean = ZeroChainAt30Hz(20, 5000);
    const DmocapCorruption noisy = CorruptWithSeed(clean, options, 3);
    // n = K·J independent samples per axis: SD has SE ≈ σ/√(2n).
    const double n = 20.0 * 5000.0;
    for (int d = 0; d < 3; ++d) {
      double sum_squares = 0.0;
      for (const motion::Frame& frame : noisy.recording.frames) {
        sum_squares += frame.positions_m.row(d).squaredNorm();
      }
      const double sigma_m = d == depth_axis ? 0.025 : 0.015;
      EXPECT_NEAR(std::sqrt(sum_squares / n), sigma_m, 4.0 * sigma_m / std::sqrt(2.0 * n))
          << "axis " << d << ", depth axis " << depth_axis;
    }
  }
}

TEST(AddDmocap, BiasIsStationaryFromTheFirstFrameWithItsSigma) {
  DmocapOptions options = Silent();
  options.bias_sigma_m = 0.03;
  options.bias_correlation_time_s = 1.5;
  const int joints = 200;
  const int frames = 3000;
  const DmocapCorruption noisy = CorruptWithSeed(ZeroChainAt30Hz(joints, frames), options, 4);
  // Frame 0 across 3·J independent draws: SD has SE σ/√(2·3J).
  const double first_sd_m =
      std::sqrt(noisy.recording.frames[0].positions_m.squaredNorm() / (3.0 * joints));
  EXPECT_NEAR(first_sd_m, 0.03, 4.0 * 0.03 / std::sqrt(6.0 * joints));
  // Over all frames: 600 AR(1) series of ρ = e^{−Δt/τ}; the variance of s² is
  // ≈ 2σ⁴/n·(1 + ρ²)/(1 − ρ²), so SD(s)/σ ≈ sqrt((1 + ρ²)/(2n(1 − ρ²))).
  double sum_squares = 0.0;
  for (const motion::Frame& frame : noisy.recording.frames)
    sum_squares += frame.positions_m.squaredNorm();
  const double n = 3.0 * joints * frames;
  const double rho = std::exp(-(1.0 / 30.0) / 1.5);
  const double relative_se = std::sqrt((1.0 + rho * rho) / (2.0 * n * (1.0 - rho * rho)));
  EXPECT_NEAR(std::sqrt(sum_squares / n), 0.03, 4.0 * relative_se * 0.03);
}

TEST(AddDmocap, BiasLagOneAutocorrelationIsExpOfMinusTheFramesOwnDtOverTau) {
  DmocapOptions options = Silent();
  options.bias_sigma_m = 0.03;
  options.bias_correlation_time_s = 1.5;
  // Irregular capture: steps alternate 1/30 s and 4/30 s (a dropped-frame sensor).
  const motion::Recording clean = ZeroChain(200, 3001, [](int k) {
    return static_cast<int64_t>(std::llround((k / 2 * 5 + (k % 2) * 1) * 1e6 / 30.0));
  });
  const DmocapCorruption noisy = CorruptWithSeed(clean, options, 5);
  // Least-squares slope of b_k on b_{k−1} per Δt group; its SE is
  // sqrt((1 − ρ²)/n) because the innovations are independent.
  for (int group = 0; group < 2; ++group) {
    double cross = 0.0, squares = 0.0, dt_s = 0.0;
    int pairs = 0;
    for (int k = 1; k < clean.frame_count(); ++k) {
      if ((k % 2 == 1) != (group == 0)) continue;  // odd k: the 1/30 s step
      dt_s = clean.frames[k].capture_time_s() - clean.frames[k - 1].capture_time_s();
      const motion::Positions& now = noisy.recording.frames[k].positions_m;
      const motion::Positions& before = noisy.recording.frames[k - 1].positions_m;
      cross += (now.array() * before.array()).sum();
      squares += before.squaredNorm();
      pairs += static_cast<int>(now.size());
    }
    const double rho = std::exp(-dt_s / 1.5);  // (D2), Δt = 1/30 s or 4/30 s
    EXPECT_NEAR(dt_s, group == 0 ? 1.0 / 30.0 : 4.0 / 30.0, 1e-6);
    EXPECT_NEAR(cross / squares, rho, 4.5 * std::sqrt((1.0 - rho * rho) / pairs)) << "Δt " << dt_s;
  }
}

TEST(AddDmocap, SpikesCoverTheirFractionOfJointFramesForOneToThreeFrames) {
  DmocapOptions options = Silent();
  options.spike_fraction = 0.01;
  const int joints = 200;
  const int frames = 5000;
  const DmocapCorruption noisy = CorruptWithSeed(ZeroChainAt30Hz(joints, frames), options, 6);
  const std::vector<std::vector<bool>> spiked = Covered(noisy.spikes, frames, joints);
  // The output is non-zero exactly inside the reported spikes, with one
  // offset of 10–30 cm per spike.
  int spiked_count = 0;
  double sum_norm_m = 0.0;
  Eigen::Vector3d sum_direction = Eigen::Vector3d::Zero();
  for (int k = 0; k < frames; ++k) {
    for (int j = 0; j < joints; ++j) {
      const Eigen::Vector3d offset_m = noisy.recording.frames[k].positions_m.col(j);
      ASSERT_EQ(offset_m.norm() > 0.0, spiked[k][j]) << "frame " << k << " joint " << j;
      if (!spiked[k][j]) continue;
      ++spiked_count;
      EXPECT_GE(offset_m.norm(), 0.10 - 1e-12);
      EXPECT_LE(offset_m.norm(), 0.30 + 1e-12);
      sum_norm_m += offset_m.norm();
      sum_direction += offset_m.normalized();
    }
  }
  for (const NoiseEvent& spike : noisy.spikes) {
    for (int k = spike.frame + 1; k < std::min(frames, spike.frame + spike.length_frames); ++k) {
      EXPECT_TRUE(MatricesNear(noisy.recording.frames[k].positions_m.col(spike.joint),
                               noisy.recording.frames[spike.frame].positions_m.col(spike.joint),
                               0.0));
    }
  }
  // Fraction p = 1 %: about N = q·K·J spikes of E[L²] = 14/3 frames², so the
  // spiked count has SD ≈ sqrt(N·E[L²]).
  const double total = static_cast<double>(joints) * frames;
  const double events = static_cast<double>(noisy.spikes.size());
  EXPECT_NEAR(spiked_count / total, 0.01, 4.0 * std::sqrt(events * 14.0 / 3.0) / total);
  // Starts per joint-frame not in a spike: binomial with q = p/(L̄(1 − p) + p).
  const double q = options.SpikeStartProbability();
  EXPECT_NEAR(q, 0.01 / (2.0 * 0.99 + 0.01), 1e-15);
  const double free_frames = total - spiked_count;
  EXPECT_NEAR(events / free_frames, q, 4.0 * std::sqrt(q / free_frames));
  // Magnitude U[0.1, 0.3] m: mean 0.2 m, SD 0.2/√12 m per spike.
  EXPECT_NEAR(sum_norm_m / spiked_count, 0.2, 4.0 * 0.2 / std::sqrt(12.0 * events));
  // Directions uniform on the sphere: each axis has mean 0, variance 1/3.
  EXPECT_LT((sum_direction / spiked_count).cwiseAbs().maxCoeff(), 4.0 / std::sqrt(3.0 * events));
  // Lengths U{1, 2, 3}: each a third of the spikes (binomial SE).
  for (int length = 1; length <= 3; ++length) {
    const double share =
        std::count_if(noisy.spikes.begin(), noisy.spikes.end(),
                      [&](const NoiseEvent& e) { return e.length_frames == length; }) /
        events;
    EXPECT_NEAR(share, 1.0 / 3.0, 4.0 * std::sqrt(2.0 / 9.0 / events)) << "length " << length;
  }
}

TEST(AddDmocap, DropoutsRepeatTheLastValueWithConfidenceZero) {
  DmocapOptions options = Silent();
  options.jitter_sigma_m = 0.015;  // so that a repeated value is recognisable
  options.depth_jitter_sigma_m = 0.025;
  options.dropout_start_probability = 0.005;
  const int joints = 200;
  const int frames = 5000;
  const DmocapCorruption noisy = CorruptWithSeed(ZeroChainAt30Hz(joints, frames), options, 7);
  const std::vector<std::vector<bool>> dropped = Covered(noisy.dropouts, frames, joints);
  int dropped_count = 0;
  for (int k = 0; k < frames; ++k) {
    for (int j = 0; j < joints; ++j) {
      const double confidence = noisy.recording.frames[k].confidence[j];
      ASSERT_EQ(confidence, dropped[k][j] ? 0.0 : 1.0) << "frame " << k << " joint " << j;
      if (!dropped[k][j]) continue;
      ++dropped_count;
      // The repeated value is the previous frame's output (a visible value, or
      // the one an earlier burst already repeated); at frame 0 its own.
      if (k > 0) {
        EXPECT_TRUE(MatricesNear(noisy.recording.frames[k].positions_m.col(j),
                                 noisy.recording.frames[k - 1].positions_m.col(j), 0.0));
      }
    }
  }
  // Visible frames carry fresh jitter: never the previous value.
  for (int k = 1; k < frames; ++k) {
    for (int j = 0; j < joints; ++j) {
      if (dropped[k][j]) continue;
      EXPECT_NE(noisy.recording.frames[k].positions_m(0, j),
                noisy.recording.frames[k - 1].positions_m(0, j));
    }
  }
  // Starts per joint-frame not in a burst: binomial with 0.5 %.
  const double events = static_cast<double>(noisy.dropouts.size());
  const double free_frames = static_cast<double>(joints) * frames - dropped_count;
  EXPECT_NEAR(events / free_frames, 0.005, 4.0 * std::sqrt(0.005 / free_frames));
  // Lengths U{5..30}: mean 17.5, SD sqrt((26² − 1)/12) = 7.5; all in range.
  double sum_length = 0.0;
  int shortest = 1000, longest = 0;
  for (const NoiseEvent& dropout : noisy.dropouts) {
    sum_length += dropout.length_frames;
    shortest = std::min(shortest, dropout.length_frames);
    longest = std::max(longest, dropout.length_frames);
  }
  EXPECT_NEAR(sum_length / events, 17.5, 4.0 * 7.5 / std::sqrt(events));
  EXPECT_EQ(shortest, 5);
  EXPECT_EQ(longest, 30);
}

TEST(AddDmocap, ModelOnAStaticTruthHasTheClosedFormPerCoordinateRmse) {
  // With a static truth a repeated value is as wrong as a fresh one, so the
  // per-coordinate MSE is the sum of the parts (D1)-(D3):
  //   (2·1.5² + 2.5²)/3 + 3² + p·E[m²]/3 cm², E[m²] = (30³ − 10³)/(3·20) cm².
  const int joints = 200;
  const int frames = 3000;
  const DmocapCorruption noisy =
      CorruptWithSeed(ZeroChainAt30Hz(joints, frames), DmocapOptions{}, 8);
  double sum_squares = 0.0;
  for (const motion::Frame& frame : noisy.recording.frames)
    sum_squares += frame.positions_m.squaredNorm();
  const double rmse_cm = 100.0 * std::sqrt(sum_squares / (3.0 * joints * frames));
  const double expected_cm =
      std::sqrt((2.0 * 1.5 * 1.5 + 2.5 * 2.5) / 3.0 + 9.0 + 0.01 * (27000.0 - 1000.0) / 60.0 / 3.0);
  // The bias dominates the sampling error (its SD estimate has SE ≈ 0.4 %).
  EXPECT_NEAR(rmse_cm, expected_cm, 0.02 * expected_cm);
}

TEST(AddDmocap, EachProcessKeepsItsRealisationWhenAnotherIsSwitchedOff) {
  DmocapOptions bias_only = Silent();
  bias_only.bias_sigma_m = 0.03;
  DmocapOptions bias_and_spikes = bias_only;
  bias_and_spikes.spike_fraction = 0.05;
  const motion::Recording clean = ZeroChainAt30Hz(20, 500);
  const DmocapCorruption a = CorruptWithSeed(clean, bias_only, 11);
  const DmocapCorruption b = CorruptWithSeed(clean, bias_and_spikes, 11);
  ASSERT_FALSE(b.spikes.empty());
  const std::vector<std::vector<bool>> spiked = Covered(b.spikes, 500, 20);
  for (int k = 0; k < 500; ++k) {
    for (int j = 0; j < 20; ++j) {
      if (spiked[k][j]) continue;
      EXPECT_TRUE(MatricesNear(a.recording.frames[k].positions_m.col(j),
                               b.recording.frames[k].positions_m.col(j), 0.0));
    }
  }
}

TEST(AddDmocap, SameSeedSameCorruptionAndOtherSeedsDiffer) {
  const motion::Recording clean = ZeroChainAt30Hz(10, 600);
  const DmocapCorruption a = CorruptWithSeed(clean, DmocapOptions{}, 21);
  const DmocapCorruption b = CorruptWithSeed(clean, DmocapOptions{}, 21);
  const DmocapCorruption c = CorruptWithSeed(clean, DmocapOptions{}, 22);
  ASSERT_EQ(a.dropouts.size(), b.dropouts.size());
  ASSERT_EQ(a.spikes.size(), b.spikes.size());
  double largest_difference_m = 0.0;
  for (int k = 0; k < clean.frame_count(); ++k) {
    EXPECT_TRUE(
        MatricesNear(a.recording.frames[k].positions_m, b.recording.frames[k].positions_m, 0.0));
    EXPECT_TRUE(
        MatricesNear(a.recording.frames[k].confidence, b.recording.frames[k].confidence, 0.0));
    largest_difference_m = std::max(largest_difference_m, (a.recording.frames[k].positions_m -
                                                           c.recording.frames[k].positions_m)
                                                              .cwiseAbs()
                                                              .maxCoeff());
  }
  EXPECT_GT(largest_difference_m, 0.01);
}

TEST(DmocapOptions, DefaultsAreTheDesignsAndValid) {
  const DmocapOptions options;
  EXPECT_THAT(options.Validate(), IsOk());
  // design.md "Evaluation protocol".
  EXPECT_EQ(options.jitter_sigma_m, 0.015);
  EXPECT_EQ(options.depth_jitter_sigma_m, 0.025);
  EXPECT_EQ(options.depth_axis, 2);
  EXPECT_EQ(options.bias_sigma_m, 0.03);
  EXPECT_EQ(options.bias_correlation_time_s, 1.5);
  EXPECT_EQ(options.spike_fraction, 0.01);
  EXPECT_EQ(options.dropout_start_probability, 0.005);
  EXPECT_EQ(options.dropout_min_frames, 5);
  EXPECT_EQ(options.dropout_max_frames, 30);
}

TEST(DmocapOptions, RejectsWhatTheModelCannotUse) {
  const auto with = [](auto change) {
    DmocapOptions options;
    change(options);
    return options.Validate();
  };
  EXPECT_THAT(with([](DmocapOptions& o) { o.jitter_sigma_m = -1.0; }),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("jitter_sigma_m")));
  EXPECT_THAT(with([](DmocapOptions& o) { o.depth_axis = 3; }),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("depth_axis")));
  EXPECT_THAT(with([](DmocapOptions& o) { o.bias_correlation_time_s = 0.0; }),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bias_correlation_time_s")));
  EXPECT_THAT(with([](DmocapOptions& o) { o.spike_fraction = 1.0; }),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("spike_fraction")));
  EXPECT_THAT(with([](DmocapOptions& o) { o.dropout_start_probability = std::nan(""); }),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("dropout_start_probability")));
  EXPECT_THAT(with([](DmocapOptions& o) { o.spike_max_m = 0.05; }),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("spike_max_m")));
  EXPECT_THAT(with([](DmocapOptions& o) { o.dropout_min_frames = 40; }),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("dropout")));
  EXPECT_THAT(with([](DmocapOptions& o) { o.spike_min_frames = 0; }),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("spike")));
}

TEST(AddDmocap, RejectsMisshapenFrames) {
  motion::Recording clean = ZeroChainAt30Hz(3, 5);
  clean.frames[4].confidence = Eigen::VectorXd::Ones(2);
  std::mt19937_64 engine(1);
  EXPECT_THAT(AddDmocap(clean, DmocapOptions{}, engine),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 4")));
}

}  // namespace
}  // namespace mocap::noise
