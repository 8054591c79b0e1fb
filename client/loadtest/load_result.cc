#include "client/loadtest/load_result.h"

#include <cmath>
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "client/loadtest/latency_stats.h"

namespace mocap::loadtest {

double LoadResult::LatencyP(double p) const { return Percentile(latency_ms, p); }

void PrintResult(const LoadResult& r) {
  std::printf("  %-26s %d admitted, %d rejected\n", "sessions", r.admitted, r.rejected);
  std::printf("  %-26s %lld sent, %lld received, %lld lost\n", "frames",
              static_cast<long long>(r.sent), static_cast<long long>(r.received),
              static_cast<long long>(r.lost));
  if (r.reconnects > 0) std::printf("  %-26s %d\n", "resumed after a break", r.reconnects);
  std::printf("  %-26s %s\n", "latency (ms)", LatencyLine(r.latency_ms).c_str());
  std::printf("  %-26s p50 %.0f  p99 %.0f\n", "server processing (us)",
              Percentile(r.processing_us, 50), Percentile(r.processing_us, 99));
  std::printf("  %-26s %.1f frames/s\n", "throughput", r.throughput_fps);
  std::string codes;
  for (const auto& [code, count] : r.status_codes) absl::StrAppend(&codes, code, " ", count, "  ");
  std::printf("  %-26s %s\n", "final status", codes.c_str());
  if (r.server_cpu_percent) {
    std::printf("  %-26s CPU %.0f%% (100%% = one core), RSS %.1f MB\n", "server",
                *r.server_cpu_percent, *r.server_rss_mb);
  }
  if (r.server_cpu_us_per_frame) {
    std::printf("  %-26s %.1f us per frame answered\n", "server CPU", *r.server_cpu_us_per_frame);
  }
  if (r.client_cpu_percent) {
    std::printf("  %-26s CPU %.0f%% (this load client)\n", "client", *r.client_cpu_percent);
  }
}

void ResultJson(io::JsonWriter& json, const LoadResult& r) {
  auto optional_number = [&json](const std::optional<double>& value) {
    json.Number(value.value_or(std::nan("")));  // NaN is written as null
  };
  json.Key("sessions").Number(r.sessions);
  json.Key("sessions_admitted").Number(r.admitted);
  json.Key("sessions_rejected").Number(r.rejected);
  json.Key("frames_sent").Number(static_cast<double>(r.sent));
  json.Key("frames_received").Number(static_cast<double>(r.received));
  json.Key("frames_lost").Number(static_cast<double>(r.lost));
  json.Key("frames_unexpected").Number(static_cast<double>(r.unexpected));
  json.Key("reconnects").Number(r.reconnects);
  json.Key("latency_ms");
  LatencyJson(json, r.latency_ms);
  json.Key("throughput_fps").Number(r.throughput_fps);
  json.Key("offered_fps").Number(r.offered_fps);
  json.Key("server_processing_us").BeginObject();
  json.Key("p50").Number(Percentile(r.processing_us, 50));
  json.Key("p99").Number(Percentile(r.processing_us, 99));
  json.EndObject();
  json.Key("status_codes").BeginObject();
  for (const auto& [code, count] : r.status_codes) json.Key(code).Number(count);
  json.EndObject();
  json.Key("server_cpu_percent");
  optional_number(r.server_cpu_percent);
  json.Key("server_rss_mb");
  optional_number(r.server_rss_mb);
  json.Key("client_cpu_percent");
  optional_number(r.client_cpu_percent);
  if (r.server_cpu_us_per_frame) {
    json.Key("server_cpu_us_per_frame").Number(*r.server_cpu_us_per_frame);
  }
}

bool Sustainable(const LoadResult& r, double p99_ms) {
  return r.rejected == 0 && r.lost == 0 && r.unexpected == 0 && !r.latency_ms.empty() &&
         r.LatencyP(99) <= p99_ms && r.status_codes.size() == 1 && r.status_codes.count("OK") == 1;
}

}  // namespace mocap::loadtest
