// ProcessSample: a process's CPU time and resident size as Linux's /proc
// shows them, sampled at the start and end of a load generator's measured
// window for the server and for the generator itself.
//
//   CPU % over a window = 100 · (cpu_s(after) − cpu_s(before)) / (at(after) − at(before))
//
// (100 % = one core busy), cpu_s = (utime + stime) / CLK_TCK from
// /proc/PID/stat, rss_mb = VmRSS of /proc/PID/status / 1024, and
//
//   CPU µs per frame = 10⁶ · (cpu_s(after) − cpu_s(before)) / frames answered in the window
//
//   std::optional<ProcessSample> before = SampleProcess(pid);
//   ...
//   std::optional<double> cpu = CpuPercent(before, SampleProcess(pid));
//   std::optional<double> per_frame = CpuUsPerFrame(before, SampleProcess(pid), 4500);
#ifndef MOCAP_CLIENT_LOADTEST_PROCESS_SAMPLE_H_
#define MOCAP_CLIENT_LOADTEST_PROCESS_SAMPLE_H_

#include <chrono>
#include <cstdint>
#include <optional>

namespace mocap::loadtest {

struct ProcessSample {
  double cpu_s = 0.0;                        // user + system CPU time so far, seconds
  double rss_mb = 0.0;                       // resident set size, MiB
  std::chrono::steady_clock::time_point at;  // when it was taken
};

// The process's sample now; nullopt when /proc has no such process or its
// stat line does not parse.
std::optional<ProcessSample> SampleProcess(int64_t pid);

// CPU % between two samples (formula above); nullopt unless both exist and
// `after` is later.
std::optional<double> CpuPercent(const std::optional<ProcessSample>& before,
                                 const std::optional<ProcessSample>& after);

// CPU µs per frame between two samples (formula above); nullopt unless both
// exist, `after` is later and frames > 0. /proc counts in clock ticks
// (10 ms at CLK_TCK 100), so the window needs thousands of frames for the
// quotient to mean something.
std::optional<double> CpuUsPerFrame(const std::optional<ProcessSample>& before,
                                    const std::optional<ProcessSample>& after, int64_t frames);

}  // namespace mocap::loadtest

#endif  // MOCAP_CLIENT_LOADTEST_PROCESS_SAMPLE_H_
