#include "tests/core/filters/filter_test_util.h"

#include <cmath>
#include <random>
#include <string>

#include "Eigen/Eigenvalues"
#include "core/skeleton/builtin.h"

namespace mocap::filters::testing {
namespace {

constexpr double kPi = 3.14159265358979323846;

skeleton::Skeleton TestSkeleton(int joint_count) {
  if (joint_count == 6) return *skeleton::BuiltIn("lower6");
  std::vector<std::string> names;
  std::vector<int> parents;
  for (int j = 0; j < joint_count; ++j) {
    names.push_back("joint" + std::to_string(j));
    parents.push_back(j - 1);
  }
  return *skeleton::Skeleton::Create("chain", names, parents);
}

}  // namespace

double SineTruth(const SineTakeOptions& options, int joint, int axis, double t_s) {
  // Deterministic per joint axis: two harmonics with their own phases.
  const int c = 3 * joint + axis;
  const double phase = 0.7 * c + 0.3;
  const double ratio = 1.0 + 0.13 * (c % 5);
  const double w = 2.0 * kPi * options.frequency_hz * ratio;
  return 0.2 * joint + options.drift_mps * t_s + options.amplitude_m * std::sin(w * t_s + phase) +
         0.3 * options.amplitude_m * std::sin(2.7 * w * t_s + 2.0 * phase);
}

SyntheticTake MakeSineTake(const SineTakeOptions& options) {
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> standard_normal(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  SyntheticTake take;
  take.recording.skeleton = TestSkeleton(options.joint_count);
  take.recording.nominal_rate_hz = options.rate_hz;
  take.recording.source = "synthetic:sine";
  for (int k = 0; k < options.frame_count; ++k) {
    // Every draw happens for every frame, so takes that differ only in
    // jitter, drops or spikes share the same noise on the frames they keep.
    const double jitter_draw = unit(rng);
    const double drop_draw = unit(rng);
    int64_t time_us = motion::UniformTimeUs(k, options.rate_hz);
    if (k > 0) time_us += std::llround((2.0 * jitter_draw - 1.0) * options.jitter_us);
    const bool dropped = k > 0 && drop_draw < options.drop_probability;
    motion::Frame frame = motion::Frame::Zero(options.joint_count, time_us);
    motion::Positions truth(3, options.joint_count);
    for (int j = 0; j < options.joint_count; ++j) {
      const bool spike = unit(rng) < options.spike_probability;
      for (int i = 0; i < 3; ++i) {
        truth(i, j) = SineTruth(options, j, i, frame.capture_time_s());
        frame.positions_m(i, j) = truth(i, j) + options.noise_sigma_m * standard_normal(rng) +
                                  (spike ? options.spike_m : 0.0);
      }
    }
    if (dropped) continue;
    take.recording.frames.push_back(std::move(frame));
    take.truth.push_back(std::move(truth));
  }
  return take;
}

::testing::AssertionResult IsSymmetricPositiveDefinite(const Eigen::MatrixXd& matrix,
                                                       double symmetry_tolerance) {
  if (matrix.rows() != matrix.cols()) return ::testing::AssertionFailure() << "not square";
  if (!matrix.allFinite()) return ::testing::AssertionFailure() << "not finite:\n" << matrix;
  const double asymmetry = (matrix - matrix.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > symmetry_tolerance * std::max(1.0, matrix.cwiseAbs().maxCoeff())) {
    return ::testing::AssertionFailure() << "asymmetry " << asymmetry << " in\n" << matrix;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(matrix);
  const double smallest = eigen.eigenvalues().minCoeff();
  if (!(smallest > 0.0)) {
    return ::testing::AssertionFailure() << "smallest eigenvalue " << smallest << " of\n" << matrix;
  }
  return ::testing::AssertionSuccess();
}

double PerCoordinateRmse(const std::vector<motion::Positions>& estimate,
                         const std::vector<motion::Positions>& truth, int first_frame) {
  double sum = 0.0;
  int64_t count = 0;
  for (size_t k = first_frame; k < estimate.size() && k < truth.size(); ++k) {
    for (Eigen::Index c = 0; c < estimate[k].size(); ++c) {
      const double e = estimate[k].data()[c] - truth[k].data()[c];
      if (std::isnan(e)) continue;
      sum += e * e;
      ++count;
    }
  }
  return count > 0 ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
}

std::vector<motion::Positions> PositionsOf(const motion::Recording& recording) {
  std::vector<motion::Positions> positions;
  positions.reserve(recording.frames.size());
  for (const motion::Frame& frame : recording.frames) positions.push_back(frame.positions_m);
  return positions;
}

}  // namespace mocap::filters::testing
