// MOCAP_CHECK_OK: the always-on check of an invariant that returns a status.
//
// Where a call returns absl::Status only because it validates what other
// callers may get wrong, and here the arguments are right by construction,
// the status is checked, not discarded: if it is not OK anyway, the program
// prints "FILE:LINE: MOCAP_CHECK_OK(expression) failed: STATUS" to stderr and
// aborts, in every build (unlike assert, not compiled out by NDEBUG). Input
// from a file or the network never goes through it: that is validated and
// answered with a status.
//
//   MOCAP_CHECK_OK(bank->SetPositions(estimate_m, bank_state));  // sizes match by construction
#ifndef MOCAP_CORE_BASE_CHECK_H_
#define MOCAP_CORE_BASE_CHECK_H_

#include "absl/base/optimization.h"
#include "absl/status/status.h"

namespace mocap::base {

// Prints the failed check and aborts.
[[noreturn]] void CheckOkFailed(const absl::Status& status, const char* expression,
                                const char* file, int line);

inline void CheckOk(const absl::Status& status, const char* expression, const char* file,
                    int line) {
  if (ABSL_PREDICT_FALSE(!status.ok())) CheckOkFailed(status, expression, file, line);
}

}  // namespace mocap::base

#define MOCAP_CHECK_OK(expression) \
  ::mocap::base::CheckOk((expression), #expression, __FILE__, __LINE__)

#endif  // MOCAP_CORE_BASE_CHECK_H_
