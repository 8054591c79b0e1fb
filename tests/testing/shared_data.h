// Where the tests find the real motion capture of ../shared/data.
//
// The data is never committed; tests that need it call
//   MOCAP_REQUIRE_SHARED_DATA(path, "cmu/asfamc/02.asf");
// which skips the test, saying which file is missing, when it is absent.
// MOCAP_SHARED_DATA in the environment overrides the folder.
#ifndef MOCAP_TESTS_TESTING_SHARED_DATA_H_
#define MOCAP_TESTS_TESTING_SHARED_DATA_H_

#include <optional>
#include <string>

#include "gtest/gtest.h"

namespace mocap::testing {

// The shared data folder (default: <project>/../shared/data).
std::string SharedDataDir();

// Full path of a file under the shared data folder, or nullopt when absent.
std::optional<std::string> SharedDataFile(const std::string& relative_path);

}  // namespace mocap::testing

#define MOCAP_REQUIRE_SHARED_DATA(variable, relative_path)                               \
  std::string variable;                                                                  \
  do {                                                                                   \
    std::optional<std::string> found_ = ::mocap::testing::SharedDataFile(relative_path); \
    if (!found_) {                                                                       \
      GTEST_SKIP() << "shared data file " << (relative_path) << " is absent under "      \
                   << ::mocap::testing::SharedDataDir() << "; this test needs it";       \
    }                                                                                    \
    variable = *found_;                                                                  \
  } while (false)

#endif  // MOCAP_TESTS_TESTING_SHARED_DATA_H_
