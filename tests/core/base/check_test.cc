// MOCAP_CHECK_OK: silent for OK, and for anything else a message naming the
// expression and the status, then abort, in this Release build too.
#include "core/base/check.h"

#include "gtest/gtest.h"

namespace mocap::base {
namespace {

absl::Status Succeeds() { return absl::OkStatus(); }
absl::Status Fails() { return absl::InvalidArgumentError("bounds component 2: [1, 0]"); }

TEST(CheckOk, AnOkStatusPassesAndTheExpressionRunsOnce) {
  int calls = 0;
  MOCAP_CHECK_OK((++calls, Succeeds()));
  EXPECT_EQ(calls, 1);
}

TEST(CheckOkDeathTest, AnotherStatusPrintsItAndAborts) {
  // The tests build with NDEBUG (Release): the check is not an assert.
  EXPECT_DEATH(MOCAP_CHECK_OK(Fails()),
               "check_test.cc:[0-9]+: MOCAP_CHECK_OK\\(Fails\\(\\)\\) failed: "
               "INVALID_ARGUMENT: bounds component 2: \\[1, 0\\]");
}

}  // namespace
}  // namespace mocap::base
