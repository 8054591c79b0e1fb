#include "core/base/check.h"

#include <cstdio>
#include <cstdlib>
#include <string>

namespace mocap::base {

void CheckOkFailed(const absl::Status& status, const char* expression, const char* file, int line) {
  std::fprintf(stderr, "%s:%d: MOCAP_CHECK_OK(%s) failed: %s\n", file, line, expression,
               status.ToString().c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace mocap::base
