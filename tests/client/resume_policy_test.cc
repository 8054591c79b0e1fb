// ResumePolicy: the wait before each attempt of a break from its constants,
// in closed form, and which codes are worth another attempt.
#include "client/lib/resume_policy.h"

#include <cmath>
#include <random>

#include "gtest/gtest.h"

namespace mocap::client {
namespace {

TEST(ResumePolicy, WaitsDoubleFromTheInitialBackoffUpToTheCap) {
  const ResumePolicy policy;  // 0.05 s doubling, capped at 2 s
  // Without jitter (U = 0): wait_n = min(2, 0.05 · 2ⁿ⁻¹).
  EXPECT_EQ(policy.WaitS(0, 0.0), 0.0);  // attempt 0 of a break: at once
  EXPECT_DOUBLE_EQ(policy.WaitS(1, 0.0), 0.05);
  EXPECT_DOUBLE_EQ(policy.WaitS(2, 0.0), 0.1);
  EXPECT_DOUBLE_EQ(policy.WaitS(3, 0.0), 0.2);
  EXPECT_DOUBLE_EQ(policy.WaitS(4, 0.0), 0.4);
  EXPECT_DOUBLE_EQ(policy.WaitS(5, 0.0), 0.8);
  EXPECT_DOUBLE_EQ(policy.WaitS(6, 0.0), 1.6);
  EXPECT_DOUBLE_EQ(policy.WaitS(7, 0.0), 2.0);  // 3.2 capped
  EXPECT_DOUBLE_EQ(policy.WaitS(19, 0.0), 2.0);
  EXPECT_DOUBLE_EQ(policy.WaitS(5000, 0.0), 2.0);  // 0.05 · 2⁴⁹⁹⁹ overflows to ∞, capped
  for (int n = 1; n <= 6; ++n) {
    EXPECT_DOUBLE_EQ(policy.WaitS(n, 0.0), 0.05 * std::pow(2.0, n - 1)) << n;
  }
  // Jitter 0.5 draws up to half of each wait away: U = 0.5 keeps 3/4 of it.
  EXPECT_DOUBLE_EQ(policy.WaitS(3, 0.5), 0.2 * 0.75);
  EXPECT_DOUBLE_EQ(policy.WaitS(10, 0.5), 2.0 * 0.75);
}

TEST(ResumePolicy, ItsOwnConstantsGiveTheirOwnSequence) {
  ResumePolicy policy;
  policy.initial_backoff_s = 0.25;
  policy.max_backoff_s = 1.0;
  policy.jitter = 0.0;
  // min(1, 0.25 · 2ⁿ⁻¹): 0.25, 0.5, 1, 1; no jitter whatever U is.
  EXPECT_DOUBLE_EQ(policy.WaitS(1, 0.9), 0.25);
  EXPECT_DOUBLE_EQ(policy.WaitS(2, 0.9), 0.5);
  EXPECT_DOUBLE_EQ(policy.WaitS(3, 0.9), 1.0);
  EXPECT_DOUBLE_EQ(policy.WaitS(4, 0.9), 1.0);
}

TEST(ResumePolicy, DrawsItsJitterFromTheCallersEngineOnlyForAWait) {
  const ResumePolicy policy;
  std::mt19937_64 rng(7);
  std::mt19937_64 copy = rng;
  EXPECT_EQ(policy.WaitS(0, rng), 0.0);
  EXPECT_EQ(rng, copy);  // attempt 0 drew nothing
  const double unit = std::uniform_real_distribution<double>(0.0, 1.0)(copy);
  EXPECT_DOUBLE_EQ(policy.WaitS(2, rng), 0.1 * (1.0 - 0.5 * unit));
  EXPECT_EQ(rng, copy);  // one draw, the same one
  // Every wait lies in (1 − jitter, 1] times the unjittered one.
  for (int n = 1; n <= 30; ++n) {
    const double wait_s = policy.WaitS(n, rng);
    EXPECT_GT(wait_s, 0.5 * policy.WaitS(n, 0.0)) << n;
    EXPECT_LE(wait_s, policy.WaitS(n, 0.0)) << n;
  }
}

TEST(ResumePolicy, ValidateNamesTheField) {
  EXPECT_TRUE(ResumePolicy{}.Validate().ok());
  ResumePolicy bad;
  bad.max_attempts = 0;
  EXPECT_EQ(bad.Validate().message(), "max_attempts must be >= 1");
  bad = {};
  bad.initial_backoff_s = 0.0;
  EXPECT_EQ(bad.Validate().code(), absl::StatusCode::kInvalidArgument);
  bad = {};
  bad.max_backoff_s = 0.01;  // below the initial 0.05
  EXPECT_EQ(bad.Validate().code(), absl::StatusCode::kInvalidArgument);
  bad = {};
  bad.jitter = std::nan("");
  EXPECT_EQ(bad.Validate().message(), "jitter must be in [0, 1]");
}

TEST(ResumePolicy, OnlyCodesOfABrokenStreamAreRetryable) {
  for (const absl::StatusCode code :
       {absl::StatusCode::kUnavailable, absl::StatusCode::kAborted, absl::StatusCode::kUnknown,
        absl::StatusCode::kInternal, absl::StatusCode::kCancelled}) {
    EXPECT_TRUE(IsRetryable(code)) << absl::StatusCodeToString(code);
  }
  for (const absl::StatusCode code :
       {absl::StatusCode::kOk, absl::StatusCode::kInvalidArgument,
        absl::StatusCode::kResourceExhausted, absl::StatusCode::kUnauthenticated,
        absl::StatusCode::kFailedPrecondition, absl::StatusCode::kDeadlineExceeded}) {
    EXPECT_FALSE(IsRetryable(code)) << absl::StatusCodeToString(code);
  }
}

}  // namespace
}  // namespace mocap::client
