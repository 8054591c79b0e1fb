// Test helpers: matrix comparison with a tolerance, and a StatusIs matcher
// (abseil 20220623 ships none).
//
//   EXPECT_TRUE(MatricesNear(actual, expected, 1e-9));
//   EXPECT_THAT(ReadBvh("missing.bvh"), StatusIs(absl::StatusCode::kNotFound,
//   HasSubstr("missing")));
#ifndef MOCAP_TESTS_TESTING_EIGEN_MATCHERS_H_
#define MOCAP_TESTS_TESTING_EIGEN_MATCHERS_H_

#include <string>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocap::testing {

// Success when both have the same shape and every |a - b| ≤ tolerance; the
// failure names the worst entry.
::testing::AssertionResult MatricesNear(const Eigen::MatrixXd& actual,
                                        const Eigen::MatrixXd& expected, double tolerance);

inline const absl::Status& GetStatus(const absl::Status& status) { return status; }
template <typename T>
const absl::Status& GetStatus(const absl::StatusOr<T>& status_or) {
  return status_or.status();
}

MATCHER_P2(StatusIs, code, message_matcher,
           std::string("has status code ") + absl::StatusCodeToString(code)) {
  const absl::Status& status = GetStatus(arg);
  if (status.code() != code) {
    *result_listener << "whose status is " << status.ToString();
    return false;
  }
  return ::testing::ExplainMatchResult(message_matcher, std::string(status.message()),
                                       result_listener);
}

MATCHER(IsOk, "is OK") {
  const absl::Status& status = GetStatus(arg);
  if (!status.ok()) *result_listener << "whose status is " << status.ToString();
  return status.ok();
}

}  // namespace mocap::testing

#endif  // MOCAP_TESTS_TESTING_EIGEN_MATCHERS_H_
