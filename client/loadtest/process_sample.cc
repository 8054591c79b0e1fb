#include "client/loadtest/process_sample.h"

#include <unistd.h>

#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace mocap::loadtest {

std::optional<ProcessSample> SampleProcess(int64_t pid) {
  ProcessSample sample;
  sample.at = std::chrono::steady_clock::now();
  std::ifstream stat(absl::StrCat("/proc/", pid, "/stat"));
  std::string line;
  if (!stat || !std::getline(stat, line)) return std::nullopt;
  // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
  const size_t close = line.rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::vector<std::string> fields = absl::StrSplit(line.substr(close + 2), ' ');
  double utime = 0, stime = 0;
  if (fields.size() < 13 || !absl::SimpleAtod(fields[11], &utime) ||
      !absl::SimpleAtod(fields[12], &stime)) {
    return std::nullopt;
  }
  sample.cpu_s = (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  std::ifstream status(absl::StrCat("/proc/", pid, "/status"));
  while (std::getline(status, line)) {
    if (absl::StartsWith(line, "VmRSS:")) {
      std::vector<std::string> parts = absl::StrSplit(line, ' ', absl::SkipEmpty());
      double kib = 0;
      if (parts.size() >= 2 && absl::SimpleAtod(parts[1], &kib)) sample.rss_mb = kib / 1024.0;
    }
  }
  return sample;
}

std::optional<double> CpuPercent(const std::optional<ProcessSample>& before,
                                 const std::optional<ProcessSample>& after) {
  if (!before || !after || !(after->at > before->at)) return std::nullopt;
  return 100.0 * (after->cpu_s - before->cpu_s) /
         std::chrono::duration<double>(after->at - before->at).count();
}

std::optional<double> CpuUsPerFrame(const std::optional<ProcessSample>& before,
                                    const std::optional<ProcessSample>& after, int64_t frames) {
  if (!before || !after || !(after->at > before->at) || frames <= 0) return std::nullopt;
  return 1e6 * (after->cpu_s - before->cpu_s) / static_cast<double>(frames);
}

}  // namespace mocap::loadtest
