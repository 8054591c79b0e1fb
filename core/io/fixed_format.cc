#include "core/io/fixed_format.h"

#include <cmath>
#include <cstdlib>

#include "absl/strings/str_format.h"

namespace mocap::io {

std::string FormatFixed(double value, int decimals) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  std::string text = absl::StrFormat("%.*f", decimals, value);
  // "-0.000" -> "0.000": only a minus sign before zeros and a point.
  if (!text.empty() && text[0] == '-' && text.find_first_not_of("0.", 1) == std::string::npos) {
    text.erase(0, 1);
  }
  return text;
}

std::string FormatSecondsFromUs(int64_t time_us) {
  const bool negative = time_us < 0;
  // Magnitude without overflow for INT64_MIN.
  const uint64_t magnitude =
      negative ? static_cast<uint64_t>(-(time_us + 1)) + 1 : static_cast<uint64_t>(time_us);
  return absl::StrFormat("%s%d.%06d", negative ? "-" : "", magnitude / 1000000,
                         magnitude % 1000000);
}

}  // namespace mocap::io
