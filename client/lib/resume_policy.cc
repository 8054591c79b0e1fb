#include "client/lib/resume_policy.h"

#include <algorithm>
#include <cmath>

namespace mocap::client {

absl::Status ResumePolicy::Validate() const {
  if (max_attempts < 1) return absl::InvalidArgumentError("max_attempts must be >= 1");
  if (!(initial_backoff_s > 0.0) || !(max_backoff_s >= initial_backoff_s)) {
    return absl::InvalidArgumentError("backoff: need 0 < initial_backoff_s <= max_backoff_s");
  }
  if (!(jitter >= 0.0 && jitter <= 1.0))
    return absl::InvalidArgumentError("jitter must be in [0, 1]");
  return absl::OkStatus();
}

double ResumePolicy::WaitS(int attempt, double unit) const {
  if (attempt <= 0) return 0.0;
  // initial · 2ⁿ⁻¹ exactly (a power-of-two scaling), capped; ldexp's overflow
  // to +∞ for a huge n is capped too.
  const double backoff_s = std::min(max_backoff_s, std::ldexp(initial_backoff_s, attempt - 1));
  return backoff_s * (1.0 - jitter * unit);
}

double ResumePolicy::WaitS(int attempt, std::mt19937_64& rng) const {
  if (attempt <= 0) return 0.0;
  return WaitS(attempt, std::uniform_real_distribution<double>(0.0, 1.0)(rng));
}

bool IsRetryable(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kAborted:
    case absl::StatusCode::kUnknown:
    case absl::StatusCode::kInternal:
    case absl::StatusCode::kCancelled:
      return true;
    default:
      return false;
  }
}

}  // namespace mocap::client
