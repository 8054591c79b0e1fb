// Shared helpers of the core/filters tests: seeded synthetic takes with
// known truth, an SPD check, and error measures.
//
//   SineTakeOptions options;  options.seed = 7;
//   SyntheticTake take = MakeSineTake(options);
//   EXPECT_TRUE(IsSymmetricPositiveDefinite(P));
//   double rmse = PerCoordinateRmse(filtered, take.truth, /*first_frame=*/30);
#ifndef MOCAP_TESTS_CORE_FILTERS_FILTER_TEST_UTIL_H_
#define MOCAP_TESTS_CORE_FILTERS_FILTER_TEST_UTIL_H_

#include <cstdint>
#include <vector>

#include "Eigen/Core"
#include "core/motion/motion.h"
#include "gtest/gtest.h"

namespace mocap::filters::testing {

struct SineTakeOptions {
  uint64_t seed = 1;
  int frame_count = 300;
  double rate_hz = 30.0;
  int joint_count = 6;             // uses the "lower6" skeleton when 6, a chain otherwise
  double amplitude_m = 0.3;        // per-axis sine amplitude
  double frequency_hz = 0.5;       // base frequency; each joint axis gets its own phase/ratio
  double drift_mps = 0.0;          // constant velocity added to every axis
  double noise_sigma_m = 0.07;     // AWGN per axis
  double spike_probability = 0.0;  // per joint-frame
  double spike_m = 0.5;            // spike added to every axis
  double drop_probability = 0.0;   // frame dropped from the recording (not frame 0)
  double jitter_us = 0.0;          // uniform ± jitter of the capture times
};

// A recording of smooth seeded motion sampled at the (possibly jittered,
// dropped) capture times, with the truth at the same times.
struct SyntheticTake {
  motion::Recording recording;           // noisy measurements
  std::vector<motion::Positions> truth;  // per frame of recording
};

SyntheticTake MakeSineTake(const SineTakeOptions& options);

// True position of joint j, axis i of a take made with these options at time t.
double SineTruth(const SineTakeOptions& options, int joint, int axis, double t_s);

::testing::AssertionResult IsSymmetricPositiveDefinite(const Eigen::MatrixXd& matrix,
                                                       double symmetry_tolerance = 1e-12);

// sqrt(mean over frames ≥ first_frame, joints, axes of (a − b)²), NaN entries skipped.
double PerCoordinateRmse(const std::vector<motion::Positions>& estimate,
                         const std::vector<motion::Positions>& truth, int first_frame = 0);

// The positions of every frame of a recording.
std::vector<motion::Positions> PositionsOf(const motion::Recording& recording);

}  // namespace mocap::filters::testing

#endif  // MOCAP_TESTS_CORE_FILTERS_FILTER_TEST_UTIL_H_
