#include "client/lib/resuming_session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "proto/wire/frame_conversion.h"
#include "proto/wire/session_config.h"

namespace mocap::client {

absl::Status FailoverOptions::Validate() const {
  if (absl::Status policy = ResumePolicy::Validate(); !policy.ok()) return policy;
  if (!(connect_timeout_s > 0.0))
    return absl::InvalidArgumentError("connect_timeout_s must be > 0");
  if (!(open_timeout_s >= 0.0) || !std::isfinite(open_timeout_s))
    return absl::InvalidArgumentError("open_timeout_s must be >= 0 (0: no bound)");
  return absl::OkStatus();
}

std::vector<std::string> SplitServers(const std::string& servers) {
  std::vector<std::string> out;
  for (absl::string_view part : absl::StrSplit(servers, ',', absl::SkipWhitespace())) {
    out.emplace_back(absl::StripAsciiWhitespace(part));
  }
  return out;
}

ResumingSession::ResumingSession(ConnectionOptions connection, FailoverOptions failover,
                                 v1::SessionOpen open, ResponseCallback callback)
    : connection_(std::move(connection)),
      failover_(std::move(failover)),
      open_(std::move(open)),
      callback_(std::move(callback)),
      jitter_rng_(failover_.jitter_seed) {
  servers_ = failover_.servers;
  if (servers_.empty()) servers_ = SplitServers(connection_.server);
}

ResumingSession::~ResumingSession() {
  session_.reset();  // cancels the stream and joins its reader before the rest goes
}

absl::StatusOr<std::unique_ptr<ResumingSession>> ResumingSession::Open(
    const ConnectionOptions& connection, const FailoverOptions& failover,
    const SessionOptions& session, ResponseCallback callback) {
  if (absl::Status valid = failover.Validate(); !valid.ok()) return valid;
  std::unique_ptr<ResumingSession> resuming(new ResumingSession(
      connection, failover,
      wire::SessionOpenToProto(session.skeleton, session.refiner,
                               session.checkpoint_interval_frames, session.sensor),
      std::move(callback)));
  if (resuming->servers_.empty()) return absl::InvalidArgumentError("no server given");
  if (absl::Status opened =
          resuming->Reconnect(absl::OkStatus(), /*advance_first=*/false, failover.open_timeout_s);
      !opened.ok()) {
    return opened;
  }
  return resuming;
}

void ResumingSession::OnResponse(const v1::RefineResponse& response) {
  {
    absl::MutexLock lock(&mutex_);
    if (response.has_result()) {
      const uint64_t sequence = response.result().sequence();
      if (delivered_ > 0 && sequence < delivered_) return;  // already delivered once
      delivered_ = sequence + 1;
    } else if (response.has_checkpoint()) {
      checkpoint_ = response.checkpoint().state();
      checkpoint_sequence_ = response.checkpoint().last_sequence();
      while (!kept_.empty() && kept_.front().sequence() <= checkpoint_sequence_) kept_.pop_front();
    } else if (response.has_summary()) {
      summary_seen_ = true;
    }
  }
  if (callback_) callback_(response);
}

absl::Status ResumingSession::TryOnce(const std::string& server, double connect_timeout_s,
                                      bool* connected) {
  ConnectionOptions connection = connection_;
  connection.server = server;
  connection.connect_timeout_s = connect_timeout_s;
  *connected = false;
  absl::StatusOr<std::unique_ptr<RefinerClient>> client = RefinerClient::Connect(connection);
  if (!client.ok()) return client.status();
  *connected = true;
  v1::SessionOpen open = open_;
  std::deque<v1::Frame> resend;
  {
    absl::MutexLock lock(&mutex_);
    open.set_resume_checkpoint(checkpoint_);
    resend = kept_;
    current_server_ = server;
  }
  absl::StatusOr<std::unique_ptr<ClientSession>> session =
      (*client)->Open(open, [this](const v1::RefineResponse& response) { OnResponse(response); });
  if (!session.ok()) return session.status();
  if (!has_opened_) {
    opened_ = (*session)->opened();
    has_opened_ = true;
  }
  // The client goes after its session (the session uses the channel).
  session_.reset();
  client_ = *std::move(client);
  session_ = *std::move(session);
  for (const v1::Frame& frame : resend) {
    if (absl::Status sent = session_->Send(frame); !sent.ok()) return sent;
  }
  return absl::OkStatus();
}

absl::Status ResumingSession::Reconnect(const absl::Status& why, bool advance_first,
                                        double timeout_s) {
  using Clock = std::chrono::steady_clock;
  session_.reset();
  client_.reset();
  absl::Status last = why;
  bool ever_connected = false;
  const Clock::time_point deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(timeout_s > 0.0 ? timeout_s : 0.0));
  auto remaining_s = [&] { return std::chrono::duration<double>(deadline - Clock::now()).count(); };
  bool timed_out = false;
  for (int attempt = 0; attempt < failover_.max_attempts; ++attempt) {
    if (attempt > 0) {
      double wait_s = failover_.WaitS(attempt, jitter_rng_);
      if (timeout_s > 0.0) wait_s = std::min(wait_s, std::max(0.0, remaining_s()));
      std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));
    }
    double connect_timeout_s = failover_.connect_timeout_s;
    if (timeout_s > 0.0) {
      // Below a millisecond left there is no attempt worth making.
      if (remaining_s() < 1e-3) {
        timed_out = true;
        break;
      }
      connect_timeout_s = std::min(connect_timeout_s, remaining_s());
    }
    if (advance_first || attempt > 0) server_index_ = (server_index_ + 1) % servers_.size();
    bool connected = false;
    last = TryOnce(servers_[server_index_], connect_timeout_s, &connected);
    ever_connected = ever_connected || connected;
    if (last.ok()) {
      if (!why.ok()) ++reconnects_;
      return absl::OkStatus();
    }
    session_.reset();
    client_.reset();
    if (!IsRetryable(last.code())) return last;
  }
  timed_out = timed_out || (timeout_s > 0.0 && remaining_s() < 1e-3);
  if (!ever_connected && timed_out) {
    // Not one connection: say what was tried and what to check, once.
    const bool tls = !connection_.tls_ca_file.empty();
    return absl::UnavailableError(
        absl::StrCat("cannot connect to mocap-refine-server at ", absl::StrJoin(servers_, ", "),
                     " within ", timeout_s, " s (", tls ? "TLS" : "plaintext",
                     "): check that the server is running there and listening on that port",
                     tls ? ", and the CA and tls_server_name" : ", and whether it expects TLS"));
  }
  return absl::Status(last.code(),
                      absl::StrCat("gave up after ", failover_.max_attempts,
                                   " attempts to (re)open the session: ", last.message()));
}

absl::Status ResumingSession::Send(uint64_t sequence, const motion::Frame& frame) {
  return Send(wire::FrameToProto(sequence, frame));
}

absl::Status ResumingSession::Send(v1::Frame proto) {
  {
    absl::MutexLock lock(&mutex_);
    kept_.push_back(proto);
  }
  absl::Status sent = session_ ? session_->Send(proto) : absl::UnavailableError("no stream");
  // A stream that ended without error before Close is broken too.
  if (sent.ok()) return sent;
  if (!IsRetryable(sent.code()) && sent.code() != absl::StatusCode::kFailedPrecondition) {
    return sent;
  }
  // Reconnect resends every kept frame, this one included.
  return Reconnect(sent, /*advance_first=*/true);
}

absl::Status ResumingSession::Close() {
  for (int round = 0; round < failover_.max_attempts; ++round) {
    const absl::Status closed = session_ ? session_->Close() : absl::UnavailableError("no stream");
    bool done = false;
    {
      absl::MutexLock lock(&mutex_);
      done = summary_seen_;
    }
    if (closed.ok() && done) return closed;
    if (!closed.ok() && !IsRetryable(closed.code())) return closed;
    if (absl::Status reopened =
            Reconnect(closed.ok() ? absl::UnavailableError("no summary") : closed,
                      /*advance_first=*/true);
        !reopened.ok()) {
      return reopened;
    }
  }
  return absl::UnavailableError("the session could not be closed cleanly");
}

int ResumingSession::reconnects() const { return reconnects_; }

std::string ResumingSession::server() const {
  absl::MutexLock lock(&mutex_);
  return current_server_;
}

size_t ResumingSession::kept_frames() const {
  absl::MutexLock lock(&mutex_);
  return kept_.size();
}

}  // namespace mocap::client
