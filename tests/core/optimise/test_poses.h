// Hand-built poses with known bone lengths for the optimise tests, in metres
// with y up, x forward and z to the right; and seeded noise helpers.
#ifndef MOCAP_TESTS_CORE_OPTIMISE_TEST_POSES_H_
#define MOCAP_TESTS_CORE_OPTIMISE_TEST_POSES_H_

#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "Eigen/Core"
#include "Eigen/QR"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"
#include "gtest/gtest.h"

namespace mocap::optimise::testing {

// Sets the named joints (a name missing from the skeleton fails the test).
inline motion::Positions PoseFromNames(
    const skeleton::Skeleton& skeleton,
    const std::vector<std::pair<std::string, Eigen::Vector3d>>& joints) {
  motion::Positions pose = motion::Positions::Zero(3, skeleton.joint_count());
  for (const auto& [name, position] : joints) {
    const int joint = skeleton.FindJoint(name);
    EXPECT_NE(joint, skeleton::kNoJoint) << name;
    if (joint != skeleton::kNoJoint) pose.col(joint) = position;
  }
  return pose;
}

// A mid-stride cmu21 pose: every bone has a different direction.
inline motion::Positions StrideCmu21(const skeleton::Skeleton& cmu21) {
  using V = Eigen::Vector3d;
  return PoseFromNames(cmu21, {{"Hips", V(0.00, 0.95, 0.00)},
                               {"LeftUpLeg", V(0.01, 0.90, -0.09)},
                               {"LeftLeg", V(0.15, 0.50, -0.11)},
                               {"LeftFoot", V(0.10, 0.08, -0.12)},
                               {"LeftToeBase", V(0.24, 0.03, -0.13)},
                               {"RightUpLeg", V(-0.01, 0.90, 0.09)},
                               {"RightLeg", V(-0.08, 0.49, 0.11)},
                               {"RightFoot", V(-0.30, 0.15, 0.12)},
                               {"RightToeBase", V(-0.22, 0.05, 0.14)},
                               {"Spine", V(0.01, 1.10, 0.00)},
                               {"Spine1", V(0.03, 1.30, 0.01)},
                               {"Neck1", V(0.04, 1.50, 0.00)},
                               {"Head", V(0.06, 1.63, 0.01)},
                               {"LeftArm", V(0.02, 1.42, -0.19)},
                               {"LeftForeArm", V(-0.06, 1.15, -0.22)},
                               {"LeftHand", V(0.02, 0.92, -0.24)},
                               {"LeftHandIndex1", V(0.05, 0.84, -0.25)},
                               {"RightArm", V(0.02, 1.42, 0.19)},
                               {"RightForeArm", V(0.12, 1.16, 0.21)},
                               {"RightHand", V(0.33, 1.05, 0.20)},
                               {"RightHandIndex1", V(0.41, 1.03, 0.20)}});
}

// lower6 in a step: LeftHip root, pelvis width 0.2 m.
inline motion::Positions StepLower6(const skeleton::Skeleton& lower6) {
  using V = Eigen::Vector3d;
  return PoseFromNames(lower6, {{"LeftHip", V(0.00, 0.92, -0.10)},
                                {"LeftKnee", V(0.16, 0.51, -0.12)},
                                {"LeftAnkle", V(0.09, 0.09, -0.12)},
                                {"RightHip", V(0.00, 0.92, 0.10)},
                                {"RightKnee", V(-0.07, 0.50, 0.12)},
                                {"RightAnkle", V(-0.28, 0.13, 0.13)}});
}

// pose + N(0, sigma_m²) per coordinate.
inline motion::Positions AddNoise(const motion::Positions& pose, double sigma_m,
                                  std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, sigma_m);
  motion::Positions noisy = pose;
  for (int j = 0; j < noisy.cols(); ++j) {
    for (int a = 0; a < 3; ++a) noisy(a, j) += noise(rng);
  }
  return noisy;
}

// A random symmetric positive-definite 3×3 covariance with standard
// deviations between about 0.3·scale_m and 1.5·scale_m and random axes.
inline Eigen::Matrix3d RandomCovariance(double scale_m, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> sigma(0.3 * scale_m, 1.5 * scale_m);
  Eigen::Matrix3d basis;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) basis(r, c) = normal(rng);
  }
  // Orthonormal axes from the QR of a Gaussian matrix.
  const Eigen::Matrix3d axes = basis.householderQr().householderQ();
  Eigen::Vector3d variances;
  for (int a = 0; a < 3; ++a) variances[a] = std::pow(sigma(rng), 2);
  return axes * variances.asDiagonal() * axes.transpose();
}

// The stacked decision vector of a pose (eq. 20): column-major 3×J is it.
inline Eigen::VectorXd Stack(const motion::Positions& pose) {
  return Eigen::Map<const Eigen::VectorXd>(pose.data(), pose.size());
}

}  // namespace mocap::optimise::testing

#endif  // MOCAP_TESTS_CORE_OPTIMISE_TEST_POSES_H_
