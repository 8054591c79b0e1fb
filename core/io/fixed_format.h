// Byte-deterministic number text for the writers of this folder: a fixed
// count of decimals, "-0.000000" written as "0.000000", nan and inf as
// "nan", "inf", "-inf"; times printed from integer microseconds so that no
// floating-point step can change a digit.
//
//   FormatFixed(-1e-9, 6);          // "0.000000"
//   FormatFixed(0.0254 / 0.45, 6);  // "0.056444"
//   FormatSecondsFromUs(-8333);     // "-0.008333"
#ifndef MOCAP_CORE_IO_FIXED_FORMAT_H_
#define MOCAP_CORE_IO_FIXED_FORMAT_H_

#include <cstdint>
#include <string>

namespace mocap::io {

// value with `decimals` digits after the point ("%.*f"), negative zero as zero.
std::string FormatFixed(double value, int decimals);

// Seconds with 6 decimals, exact for every microsecond count.
std::string FormatSecondsFromUs(int64_t time_us);

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_FIXED_FORMAT_H_
