// mocap-echo-server: gRPC's own floor for the service's capacity figures.
//
// It serves the same Refiner service (proto/mocap/refine/v1/refiner.proto)
// with gRPC's callback API and the transport settings of
// mocap-refine-server (message limits, HTTP/2 stream window, streams per
// connection, keepalive), but refines nothing: a session's SessionOpen is
// checked and answered with the resolved SessionOpened, and every Frame
// with a RefinedFrame built once per session at open, of the real server's
// shape for that skeleton (3·J positions, J sigmas, one length per bone, one
// angle per angle definition, J observed flags, a report), with only the
// frame's sequence and capture time written into it. The client's
// half-close gets a SessionSummary, then OK. No checkpoints are sent (the
// SessionOpened says checkpoint_interval_frames 0), no workers, no metrics,
// no health or reflection service.
//
// So `mocap-refine loadtest` drives it exactly as it drives the real server
// (same pacing, same frames, same client), and the server's CPU per frame
// it reports (server_cpu_us_per_frame) is what gRPC 1.51 costs on this
// machine for a stream of this shape: docs/benchmarks.md, "gRPC's floor".
//
//   build/bin/mocap-echo-server --listen 127.0.0.1:0 &      # prints the port on stderr
//   build/bin/mocap-refine loadtest --server 127.0.0.1:PORT --sessions 300 --server_pid $!
//
// Bounds: at most --max_sessions open streams (RESOURCE_EXHAUSTED beyond),
// at most kMaxQueued responses waiting per stream (reading stops until
// writes drain them, so flow control pushes back on the client), messages
// up to --max_message_bytes, and the process exits by itself after --run_s
// (or on SIGTERM/SIGINT). Bad input gets the real server's codes: a Frame
// before the SessionOpen or a second SessionOpen FAILED_PRECONDITION, an
// unknown skeleton or invalid options INVALID_ARGUMENT (the same check,
// wire::SessionConfigFromProto), a wrong position or confidence count
// INVALID_ARGUMENT naming the sequence; a sequence not above the last is
// ignored, as there.
#include <pthread.h>
#include <signal.h>
#include <time.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server.h"
#include "grpcpp/server_builder.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "proto/wire/session_config.h"
#include "proto/wire/status_conversion.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:50061",
          "HOST:PORT to serve on, this machine only (port 0: any free port)");
ABSL_FLAG(int, max_sessions, 2000, "open streams; beyond it new streams get RESOURCE_EXHAUSTED");
ABSL_FLAG(int, max_message_bytes, 1 << 20, "largest request or response message, bytes");
ABSL_FLAG(int, max_streams_per_connection, 128,
          "concurrent streams per TCP connection (HTTP/2 MAX_CONCURRENT_STREAMS)");
ABSL_FLAG(int, http2_stream_window_bytes, 64 << 10,
          "per-stream HTTP/2 receive window, bytes (fixed: no BDP probing)");
ABSL_FLAG(double, run_s, 3600.0, "exit after this long even without a signal, seconds");

namespace mocap::bench {
namespace {

namespace v1 = ::mocap::refine::v1;

// Responses waiting to be written per stream; at this many the stream stops
// reading. The real server's default inbox (--inbox_frames 64).
constexpr int kMaxQueued = 64;
constexpr int kMaxSessionsBound = 5000;  // loadtest's own kMaxSessions
constexpr double kMaxRunS = 86400.0;

// What the server sends on one stream, in order; a result carries its
// frame's sequence and capture time.
struct Outgoing {
  enum class Kind { kOpened, kResult, kSummary } kind;
  uint64_t sequence = 0;
  int64_t capture_time_us = 0;
};

// The RefinedFrame of this skeleton's shape that every frame's answer is
// made from: the field counts of the real server's results, constant
// plausible values (floats are fixed 4 bytes on the wire, so the values do
// not change the size), every joint observed, a report with a bone error.
// Timing stays 0: nothing was processed.
v1::RefinedFrame ResultTemplate(const v1::SkeletonDescription& skeleton) {
  v1::RefinedFrame result;
  const int joints = skeleton.joint_names_size();
  for (int i = 0; i < 3 * joints; ++i) result.add_positions_m(0.5f);
  for (int j = 0; j < joints; ++j) {
    result.add_position_sigma_m(0.01f);
    result.add_joint_observed(true);
  }
  for (int b = 0; b < skeleton.bones_size(); ++b) result.add_bone_lengths_m(0.3f);
  for (int a = 0; a < skeleton.angle_names_size(); ++a) result.add_angles_deg(10.0f);
  result.mutable_report()->set_bone_error_m(0.001);
  result.mutable_timing();
  result.mutable_input();
  return result;
}

// One stream. Reactions may run concurrently; everything below is under
// mutex_. One read and one write in flight at most; the next read is posted
// after the result's write has started (as the real server's inline runs do:
// the read's flow-control update then leaves in the same sendmsg).
class EchoReactor final : public grpc::ServerBidiReactor<v1::RefineRequest, v1::RefineResponse> {
 public:
  EchoReactor(std::atomic<int>* open_sessions, std::string session_id)
      : open_sessions_(open_sessions), session_id_(std::move(session_id)) {
    absl::MutexLock lock(&mutex_);
    reading_ = true;
    StartRead(&request_);
  }
  EchoReactor(const EchoReactor&) = delete;
  EchoReactor& operator=(const EchoReactor&) = delete;

  void OnReadDone(bool ok) override {
    absl::MutexLock lock(&mutex_);
    reading_ = false;
    if (!ok) {
      // Half-close (or a broken stream: OnCancel says so): the summary, then OK.
      read_closed_ = true;
      if (!end_.has_value() && opened_) Queue({Outgoing::Kind::kSummary});
      if (!end_.has_value()) end_ = absl::OkStatus();
    } else if (!end_.has_value()) {
      Handle(request_);
    }
    MaybeWrite();
    MaybeRead();
    MaybeFinish();
  }

  void OnWriteDone(bool ok) override {
    absl::MutexLock lock(&mutex_);
    writing_ = false;
    if (!ok) {
      broken_ = true;
      if (!end_.has_value()) end_ = absl::CancelledError("the stream broke while writing");
    }
    MaybeWrite();
    MaybeRead();
    MaybeFinish();
  }

  void OnCancel() override {
    absl::MutexLock lock(&mutex_);
    broken_ = true;
    if (!end_.has_value()) end_ = absl::CancelledError("the stream was cancelled");
    MaybeFinish();
  }

  void OnDone() override {
    open_sessions_->fetch_sub(1);
    delete this;
  }

 private:
  void Handle(const v1::RefineRequest& request) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    if (request.has_open()) {
      if (opened_) {
        end_ = absl::FailedPreconditionError("a second SessionOpen on an open session");
        return;
      }
      absl::StatusOr<wire::SessionConfig> config =
          wire::SessionConfigFromProto(request.open(), wire::OpenDefaults{});
      if (!config.ok()) {
        end_ = config.status();
        return;
      }
      v1::SessionOpened* opened = opened_response_.mutable_opened();
      *opened = wire::DescribeSession(*config, session_id_, kMaxQueued);
      opened->set_checkpoint_interval_frames(0);  // this server sends none
      joint_count_ = opened->skeleton().joint_names_size();
      *result_response_.mutable_result() = ResultTemplate(opened->skeleton());
      opened_ = true;
      Queue({Outgoing::Kind::kOpened});
      return;
    }
    if (!request.has_frame()) return;  // an empty message: nothing to answer
    const v1::Frame& frame = request.frame();
    if (!opened_) {
      end_ = absl::FailedPreconditionError(absl::StrCat(
          "frame ", frame.sequence(), ": sent before SessionOpen; open the session first"));
      return;
    }
    summary_.set_frames_received(summary_.frames_received() + 1);
    if (frame.sequence() <= last_sequence_) {
      summary_.set_duplicates_ignored(summary_.duplicates_ignored() + 1);
      return;
    }
    if (frame.positions_m_size() != 3 * joint_count_ ||
        (frame.confidence_size() != 0 && frame.confidence_size() != joint_count_)) {
      end_ = absl::InvalidArgumentError(absl::StrCat(
          "frame ", frame.sequence(), ": ", frame.positions_m_size(), " positions and ",
          frame.confidence_size(), " confidences for ", joint_count_, " joints (needs ",
          3 * joint_count_, " positions and 0 or ", joint_count_, " confidences)"));
      return;
    }
    last_sequence_ = frame.sequence();
    summary_.set_frames_refined(summary_.frames_refined() + 1);
    Queue({Outgoing::Kind::kResult, frame.sequence(), frame.capture_time_us()});
  }

  void Queue(Outgoing outgoing) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    queue_.push_back(outgoing);
  }

  // The head of the queue into its response (unchanged until OnWriteDone).
  void MaybeWrite() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    if (writing_ || broken_ || finished_ || queue_.empty()) return;
    const Outgoing next = queue_.front();
    queue_.pop_front();
    const v1::RefineResponse* response = &opened_response_;
    if (next.kind == Outgoing::Kind::kResult) {
      v1::RefinedFrame* result = result_response_.mutable_result();
      result->set_sequence(next.sequence);
      result->set_capture_time_us(next.capture_time_us);
      response = &result_response_;
    } else if (next.kind == Outgoing::Kind::kSummary) {
      *summary_response_.mutable_summary() = summary_;
      response = &summary_response_;
    }
    writing_ = true;
    StartWrite(response);
  }

  void MaybeRead() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    if (reading_ || read_closed_ || broken_ || finished_ || end_.has_value()) return;
    if (static_cast<int>(queue_.size()) >= kMaxQueued) return;  // flow control pushes back
    reading_ = true;
    StartRead(&request_);
  }

  // Exactly once, never with a write in flight; what was queued goes first
  // unless the stream is broken.
  void MaybeFinish() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    if (finished_ || writing_ || !end_.has_value()) return;
    if (!broken_ && !queue_.empty()) return;
    finished_ = true;
    Finish(wire::ToGrpcStatus(*end_));
  }

  std::atomic<int>* const open_sessions_;
  const std::string session_id_;
  absl::Mutex mutex_;
  v1::RefineRequest request_ ABSL_GUARDED_BY(mutex_);
  v1::RefineResponse opened_response_ ABSL_GUARDED_BY(mutex_);
  v1::RefineResponse result_response_ ABSL_GUARDED_BY(mutex_);
  v1::RefineResponse summary_response_ ABSL_GUARDED_BY(mutex_);
  v1::SessionSummary summary_ ABSL_GUARDED_BY(mutex_);
  std::deque<Outgoing> queue_ ABSL_GUARDED_BY(mutex_);
  int joint_count_ ABSL_GUARDED_BY(mutex_) = 0;
  uint64_t last_sequence_ ABSL_GUARDED_BY(mutex_) = 0;
  bool opened_ ABSL_GUARDED_BY(mutex_) = false;
  bool reading_ ABSL_GUARDED_BY(mutex_) = false;
  bool read_closed_ ABSL_GUARDED_BY(mutex_) = false;
  bool writing_ ABSL_GUARDED_BY(mutex_) = false;
  bool broken_ ABSL_GUARDED_BY(mutex_) = false;
  bool finished_ ABSL_GUARDED_BY(mutex_) = false;
  std::optional<absl::Status> end_ ABSL_GUARDED_BY(mutex_);
};

// Finishes at once with `status`, deletes itself when gRPC is done.
class RejectReactor final : public grpc::ServerBidiReactor<v1::RefineRequest, v1::RefineResponse> {
 public:
  explicit RejectReactor(const absl::Status& status) { Finish(wire::ToGrpcStatus(status)); }
  void OnDone() override { delete this; }
};

class EchoService final : public v1::Refiner::CallbackService {
 public:
  explicit EchoService(int max_sessions) : max_sessions_(max_sessions) {}

  grpc::ServerBidiReactor<v1::RefineRequest, v1::RefineResponse>* Refine(
      grpc::CallbackServerContext* /*context*/) override {
    if (open_sessions_.fetch_add(1) >= max_sessions_) {
      open_sessions_.fetch_sub(1);
      return new RejectReactor(absl::ResourceExhaustedError(
          absl::StrCat("the echo server has --max_sessions ", max_sessions_, " open sessions")));
    }
    return new EchoReactor(&open_sessions_, absl::StrCat("echo-", next_id_.fetch_add(1)));
  }
  // DescribeSkeletons is left to gRPC's default: UNIMPLEMENTED.

 private:
  const int max_sessions_;
  std::atomic<int> open_sessions_{0};
  std::atomic<uint64_t> next_id_{1};
};

// OK for HOST:PORT on this machine with PORT in 0-65535; INVALID_ARGUMENT
// naming what is wrong otherwise.
absl::Status CheckListen(const std::string& listen) {
  const size_t colon = listen.rfind(':');
  if (colon == std::string::npos) {
    return absl::InvalidArgumentError(absl::StrCat("--listen '", listen, "': needs HOST:PORT"));
  }
  const std::string host = listen.substr(0, colon);
  int port = -1;
  if (!absl::SimpleAtoi(listen.substr(colon + 1), &port) || port < 0 || port > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("--listen '", listen, "': the port must be a number in 0-65535"));
  }
  if (host != "localhost" && host != "[::1]" && host.rfind("127.", 0) != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("--listen '", listen,
                     "': a benchmark server listens on this machine only (127.x, "
                     "localhost or [::1])"));
  }
  return absl::OkStatus();
}

absl::Status CheckFlags() {
  if (absl::Status listen = CheckListen(absl::GetFlag(FLAGS_listen)); !listen.ok()) return listen;
  const int sessions = absl::GetFlag(FLAGS_max_sessions);
  if (sessions < 1 || sessions > kMaxSessionsBound) {
    return absl::InvalidArgumentError(
        absl::StrCat("--max_sessions: must be in [1, ", kMaxSessionsBound, "], got ", sessions));
  }
  for (const auto& [value, name] :
       {std::pair<int, const char*>{absl::GetFlag(FLAGS_max_message_bytes), "max_message_bytes"},
        {absl::GetFlag(FLAGS_max_streams_per_connection), "max_streams_per_connection"},
        {absl::GetFlag(FLAGS_http2_stream_window_bytes), "http2_stream_window_bytes"}}) {
    if (value < 1) {
      return absl::InvalidArgumentError(
          absl::StrCat("--", name, ": must be positive, got ", value));
    }
  }
  const double run_s = absl::GetFlag(FLAGS_run_s);
  if (!std::isfinite(run_s) || run_s <= 0.0 || run_s > kMaxRunS) {
    return absl::InvalidArgumentError(
        absl::StrCat("--run_s: must be in (0, ", kMaxRunS, "] seconds, got ", run_s));
  }
  return absl::OkStatus();
}

int Main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "mocap-echo-server [flags]: the Refiner service with no refinement, gRPC's floor for "
      "mocap-refine loadtest");
  absl::ParseCommandLine(argc, argv);
  if (absl::Status valid = CheckFlags(); !valid.ok()) {
    std::fprintf(stderr, "mocap-echo-server: %s\n", std::string(valid.message()).c_str());
    return 2;
  }
  // As in mocap-refine-server: no lock-order checking (Debian's absl has it on).
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);

  // The stop signals go to sigtimedwait below only.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  EchoService service(absl::GetFlag(FLAGS_max_sessions));
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(absl::GetFlag(FLAGS_listen), grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&service);
  // The transport of mocap-refine-server (server/refiner_server.cc), so that
  // only what happens above gRPC differs.
  builder.SetMaxReceiveMessageSize(absl::GetFlag(FLAGS_max_message_bytes));
  builder.SetMaxSendMessageSize(absl::GetFlag(FLAGS_max_message_bytes));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 60000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 20000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS,
                             absl::GetFlag(FLAGS_max_streams_per_connection));
  builder.AddChannelArgument(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES,
                             absl::GetFlag(FLAGS_http2_stream_window_bytes));
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    std::fprintf(stderr, "mocap-echo-server: cannot listen on '%s'\n",
                 absl::GetFlag(FLAGS_listen).c_str());
    return 1;
  }
  std::fprintf(stderr, "{\"event\":\"echo_server_started\",\"port\":%d}\n", port);
  std::fflush(stderr);

  // A stop signal, or --run_s from now (an interrupted wait waits only for
  // what is left).
  const auto stop_at = std::chrono::steady_clock::now() +
                       std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                           std::chrono::duration<double>(absl::GetFlag(FLAGS_run_s)));
  int signal_number = -1;
  while (signal_number < 0) {
    const int64_t left_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                stop_at - std::chrono::steady_clock::now())
                                .count();
    if (left_ns <= 0) break;
    timespec timeout{};
    timeout.tv_sec = static_cast<time_t>(left_ns / 1000000000);
    timeout.tv_nsec = static_cast<long>(left_ns % 1000000000);
    signal_number = sigtimedwait(&stop_signals, nullptr, &timeout);
    if (signal_number < 0 && errno != EINTR) break;  // EAGAIN: --run_s has passed
  }
  // Open streams are cancelled; their clients see UNAVAILABLE or CANCELLED.
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(500));
  std::fprintf(stderr, "{\"event\":\"echo_server_stopped\",\"reason\":\"%s\"}\n",
               signal_number < 0 ? "run_s" : "signal");
  return 0;
}

}  // namespace
}  // namespace mocap::bench

int main(int argc, char** argv) { return mocap::bench::Main(argc, argv); }
