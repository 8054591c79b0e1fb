#include "client/loadtest/load_config.h"

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace mocap::loadtest {

absl::Status LoadConfig::Validate() const {
  if (sessions < 1 || sessions > kMaxSessions) {
    return absl::InvalidArgumentError(absl::StrCat("sessions: must be in [1, ", kMaxSessions, "]"));
  }
  if (!(ramp_s >= 0 && ramp_s <= kMaxDurationS)) {
    return absl::InvalidArgumentError(
        absl::StrCat("ramp_s: must be in [0, ", kMaxDurationS, "] s"));
  }
  if (!(duration_s > 0 && duration_s <= kMaxDurationS)) {
    return absl::InvalidArgumentError(
        absl::StrCat("duration_s: must be in (0, ", kMaxDurationS, "] s"));
  }
  if (sender_threads < 1 || sender_threads > kMaxSenderThreads) {
    return absl::InvalidArgumentError(
        absl::StrCat("sender_threads: must be in [1, ", kMaxSenderThreads, "]"));
  }
  if (resume.max_attempts > kMaxResumeAttempts) {
    return absl::InvalidArgumentError(
        absl::StrCat("resume.max_attempts: must be in [1, ", kMaxResumeAttempts, "]"));
  }
  if (absl::Status policy = resume.Validate(); !policy.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("resume: ", policy.message()));
  }
  return absl::OkStatus();
}

absl::Status CheckLoopback(const std::string& server) {
  std::string host = server.substr(0, server.rfind(':'));
  if (absl::StartsWith(host, "ipv4:")) host = host.substr(5);
  if (absl::StartsWith(host, "ipv6:")) host = host.substr(5);
  if (host == "localhost" || host == "[::1]" || absl::StartsWith(host, "127.")) {
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(
      absl::StrCat("--server ", server,
                   ": loadtest only targets a server on this machine (127.x, localhost, "
                   "[::1])"));
}

}  // namespace mocap::loadtest
