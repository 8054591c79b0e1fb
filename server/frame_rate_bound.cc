#include "server/frame_rate_bound.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace mocap::server {
namespace {

constexpr double kRounding = 1e-9;

}  // namespace

absl::Status FrameRateBound::Options::Validate() const {
  if (!std::isfinite(factor) || (factor != 0.0 && (factor < 1.0 || factor > 1000.0))) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame_rate_factor: must be 0 (no bound) or in [1, 1000], got ", factor));
  }
  if (!std::isfinite(burst_s) || burst_s < 0.0 || burst_s > 3600.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame_burst_s: must be in [0, 3600] seconds, got ", burst_s));
  }
  return absl::OkStatus();
}

FrameRateBound::FrameRateBound(Options options, double nominal_rate_hz, absl::Time start)
    : rate_hz_(options.factor * nominal_rate_hz),
      capacity_(std::max(1.0, options.burst_s * nominal_rate_hz)),
      tokens_(capacity_),
      last_(start) {}

void FrameRateBound::Refill(absl::Time now) {
  if (now <= last_) return;
  tokens_ = std::min(capacity_, tokens_ + rate_hz_ * absl::ToDoubleSeconds(now - last_));
  last_ = now;
}

bool FrameRateBound::Within(absl::Time now) {
  Refill(now);
  // Tokens accrue in floating-point steps (ten of 0.1 make 0.999...): a
  // token short by rounding only is a token.
  return tokens_ >= 1.0 - kRounding;
}

void FrameRateBound::Take(absl::Time now) {
  Refill(now);
  tokens_ = std::max(0.0, tokens_ - 1.0);
}

}  // namespace mocap::server
