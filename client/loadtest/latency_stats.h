// Latency statistics of the subcommands that measure a server (stream,
// loadtest): the nearest-rank percentile of a sorted sample and the summary
// they print and write as JSON.
//
//   std::sort(latency_ms.begin(), latency_ms.end());
//   double p99 = Percentile(latency_ms, 99.0);     // nearest rank: ⌈p/100 · n⌉-th value
//   std::printf("%s\n", LatencyLine(latency_ms).c_str());
#ifndef MOCAP_CLIENT_LOADTEST_LATENCY_STATS_H_
#define MOCAP_CLIENT_LOADTEST_LATENCY_STATS_H_

#include <string>
#include <vector>

#include "core/io/json_writer.h"

namespace mocap::loadtest {

// Nearest-rank percentile (p in [0, 100]) of an ascending sample; NaN if empty.
double Percentile(const std::vector<double>& sorted, double p);

// The latency summary both subcommands print, of an ascending sample in ms:
// "p50 1.23  p90 ...  p99 ...  p99.9 ...  max ...".
std::string LatencyLine(const std::vector<double>& sorted_ms);
// The same as a JSON object {"p50", "p90", "p99", "p999", "max"} (NaN -> null).
void LatencyJson(io::JsonWriter& json, const std::vector<double>& sorted_ms);

}  // namespace mocap::loadtest

#endif  // MOCAP_CLIENT_LOADTEST_LATENCY_STATS_H_
