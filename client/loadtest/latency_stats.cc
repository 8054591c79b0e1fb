#include "client/loadtest/latency_stats.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"

namespace mocap::loadtest {

double Percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return std::nan("");
  const double rank = std::ceil(p / 100.0 * static_cast<double>(sorted.size())) - 1.0;
  const double clamped = std::clamp(rank, 0.0, static_cast<double>(sorted.size() - 1));
  return sorted[static_cast<size_t>(clamped)];
}

std::string LatencyLine(const std::vector<double>& sorted_ms) {
  return absl::StrFormat("p50 %.2f  p90 %.2f  p99 %.2f  p99.9 %.2f  max %.2f",
                         Percentile(sorted_ms, 50), Percentile(sorted_ms, 90),
                         Percentile(sorted_ms, 99), Percentile(sorted_ms, 99.9),
                         Percentile(sorted_ms, 100));
}

void LatencyJson(io::JsonWriter& json, const std::vector<double>& sorted_ms) {
  json.BeginObject();
  json.Key("p50").Number(Percentile(sorted_ms, 50));
  json.Key("p90").Number(Percentile(sorted_ms, 90));
  json.Key("p99").Number(Percentile(sorted_ms, 99));
  json.Key("p999").Number(Percentile(sorted_ms, 99.9));
  json.Key("max").Number(Percentile(sorted_ms, 100));
  json.EndObject();
}

}  // namespace mocap::loadtest
