// Hostile and broken clients against a real mocap-refine-server process on
// loopback: each test performs one attack and then checks that the server
// refused it the documented way and still serves a well-behaved client
// (docs/reliability.md, "Limits"). Waits are bounded; nothing asserts on
// speed.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "grpcpp/client_context.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/channel_arguments.h"
#include "gtest/gtest.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "proto/wire/session_config.h"
#include "proto/wire/status_conversion.h"
#include "server/checkpoint_state.h"
#include "server/json_logger.h"
#include "server/session.h"
#include "server/session_memory_budget.h"
#include "tests/server/grpc_probe.h"
#include "tests/server/server_process.h"
#include "tests/server/tcp_proxy.h"
#include "tests/server/test_certificates.h"
#include "tests/server/test_server.h"

#ifndef MOCAP_CLI_BINARY
#error "MOCAP_CLI_BINARY must name the mocap-refine executable"
#endif

namespace mocap::testing {
namespace {

using ::testing::HasSubstr;
using Stream = grpc::ClientReaderWriter<v1::RefineRequest, v1::RefineResponse>;

std::chrono::system_clock::time_point In(int seconds) {
  return std::chrono::system_clock::now() + std::chrono::seconds(seconds);
}

// A well-behaved lower6 session: opens, refines 5 frames, half-closes; true
// if all of it worked with status OK.
bool ServesAWellBehavedClient(const Server& server) {
  auto stub = v1::Refiner::NewStub(server.Channel());
  grpc::ClientContext context;
  context.set_deadline(In(30));
  std::unique_ptr<Stream> stream = stub->Refine(&context);
  if (!stream->Write(BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman))) return false;
  for (const v1::Frame& frame : WalkFrames("lower6", 5.0 / 30.0, 30.0, 5)) {
    if (!stream->Write(FrameRequest(frame))) return false;
  }
  stream->WritesDone();
  int results = 0;
  v1::RefineResponse response;
  while (stream->Read(&response)) results += response.has_result() ? 1 : 0;
  const grpc::Status status = stream->Finish();
  EXPECT_TRUE(status.ok()) << status.error_code() << " " << status.error_message();
  return status.ok() && results == 5;
}

// Lines of a log holding both a and b.
int LinesWith(const std::string& log, absl::string_view a, absl::string_view b) {
  int count = 0;
  for (absl::string_view line : absl::StrSplit(log, '\n')) {
    count += absl::StrContains(line, a) && absl::StrContains(line, b) ? 1 : 0;
  }
  return count;
}

// The longest line of a log.
size_t LongestLine(const std::string& log) {
  size_t longest = 0;
  for (absl::string_view line : absl::StrSplit(log, '\n')) longest = std::max(longest, line.size());
  return longest;
}

// The first SessionOpen of issue 17 allocated a window of 2·10⁹ frames and
// aborted the process. Now the rate and the window are bounded
// (pipeline::kMaxNominalRateHz, kMaxLagMs, kMaxLagFrames) and each
// refusal names the field and its limit; the process lives on.
TEST(HostileProcess, AnAbsurdRateOrLagIsRefusedNamingTheLimitAndTheServerLives) {
  Server server("absurd_open");
  ASSERT_GT(server.port(), 0);
  auto stub = v1::Refiner::NewStub(server.Channel());

  const grpc::Status rate = OpenOnce(*stub, BareOpenRequest("cmu21", 4e8, 5000), In(30));
  EXPECT_EQ(rate.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(rate.error_message(), HasSubstr("SessionOpen.nominal_rate_hz"));
  EXPECT_THAT(rate.error_message(), HasSubstr("1000"));

  // 1000 Hz is allowed, but 5 s of it is 5000 frames: above the 600-frame window.
  const grpc::Status window = OpenOnce(*stub, BareOpenRequest("cmu21", 1000.0, 5000), In(30));
  EXPECT_EQ(window.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(window.error_message(), HasSubstr("SessionOpen.lag_ms"));
  EXPECT_THAT(window.error_message(), HasSubstr("600 frames"));

  // One lag limit everywhere: 5000 ms is the proto's, the wire layer's and the core's.
  const grpc::Status lag = OpenOnce(*stub, BareOpenRequest("lower6", 30.0, 5001), In(30));
  EXPECT_EQ(lag.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(lag.error_message(), HasSubstr("at most 5000 ms"));
  EXPECT_TRUE(OpenOnce(*stub, BareOpenRequest("lower6", 30.0, 5000), In(30)).ok());

  EXPECT_FALSE(server.process().Wait(absl::ZeroDuration()).has_value()) << server.process().log();
  EXPECT_TRUE(ServesAWellBehavedClient(server));
}

// cmu21 at 120 Hz with a 5 s lag made a 1.96 MB checkpoint against a 1 MiB
// message limit: the first checkpoint ended the session. Such a set-up is now
// refused at open naming the limit (--max_checkpoint_bytes, 512 KiB = 524288
// bytes by default, below the message limit); one whose checkpoints fit runs
// and its checkpoints arrive, each within the limit.
TEST(HostileProcess, ASessionWhoseCheckpointsWouldNotFitIsRefusedAtOpen) {
  Server server("checkpoint_size");
  ASSERT_GT(server.port(), 0);
  auto stub = v1::Refiner::NewStub(server.Channel());
  const grpc::Status big = OpenOnce(*stub, BareOpenRequest("cmu21", 120.0, 5000), In(30));
  EXPECT_EQ(big.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(big.error_message(), HasSubstr("--max_checkpoint_bytes"));
  EXPECT_THAT(big.error_message(), HasSubstr("524288"));

  // 1 s of lag at 30 Hz (30 frames, ~0.15 MB) with a checkpoint every 30
  // frames fits both the message limit and the bytes-per-frame bound.
  grpc::ClientContext context;
  context.set_deadline(In(60));
  std::unique_ptr<Stream> stream = stub->Refine(&context);
  ASSERT_TRUE(stream->Write(BareOpenRequest("cmu21", 30.0, 1000, pipeline::Method::kDefault, 30)));
  const std::vector<v1::Frame> frames = WalkFrames("cmu21", 3.0, 30.0, 21);
  for (const v1::Frame& frame : frames) ASSERT_TRUE(stream->Write(FrameRequest(frame)));
  stream->WritesDone();
  int results = 0;
  int checkpoints = 0;
  v1::RefineResponse response;
  while (stream->Read(&response)) {
    results += response.has_result() ? 1 : 0;
    if (response.has_checkpoint()) {
      ++checkpoints;
      EXPECT_LE(response.ByteSizeLong(), 1u << 20);
    }
  }
  const grpc::Status status = stream->Finish();
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(results, static_cast<int>(frames.size()));
  EXPECT_EQ(checkpoints, static_cast<int>(frames.size()) / 30);
}

// A checkpoint every frame of a 0.15 MB state is 0.15 MB per frame of
// encoding and sending: refused at open with the smallest interval allowed
// (--max_checkpoint_bytes_per_frame, 16 KiB per frame by default).
TEST(HostileProcess, ACheckpointEveryFrameOfALargeStateIsRefused) {
  Server server("checkpoint_rate");
  ASSERT_GT(server.port(), 0);
  auto stub = v1::Refiner::NewStub(server.Channel());
  const grpc::Status every_frame =
      OpenOnce(*stub, BareOpenRequest("cmu21", 30.0, 1000, pipeline::Method::kDefault, 1), In(30));
  EXPECT_EQ(every_frame.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(every_frame.error_message(), HasSubstr("SessionOpen.checkpoint_interval_frames"));
  EXPECT_THAT(every_frame.error_message(), HasSubstr("--max_checkpoint_bytes_per_frame"));
  EXPECT_TRUE(ServesAWellBehavedClient(server));
}

// A 900 kB skeleton name: the client gets INVALID_ARGUMENT (not
// RESOURCE_EXHAUSTED for a trailer above gRPC's metadata limit) with a short
// message, and no log line carries the name whole.
TEST(HostileProcess, AHugeSkeletonNameIsNotEchoedWhole) {
  Server server("huge_name");
  ASSERT_GT(server.port(), 0);
  auto stub = v1::Refiner::NewStub(server.Channel());
  const grpc::Status status =
      OpenOnce(*stub, BareOpenRequest(std::string(900'000, 'x'), 30.0, 0), In(30));
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
  EXPECT_THAT(status.error_message(), HasSubstr("SessionOpen.skeleton"));
  EXPECT_THAT(status.error_message(), HasSubstr("(900000 bytes)"));
  EXPECT_LE(status.error_message().size(), wire::kMaxStatusMessageBytes + 32);
  ASSERT_TRUE(WaitUntil([&] { return absl::StrContains(server.process().log(), "session_failed"); },
                        absl::Seconds(10)));
  // A line: its fixed fields plus at most a few strings of kMaxLogStringBytes.
  EXPECT_LT(LongestLine(server.process().log()), 4 * server::kMaxLogStringBytes);
  EXPECT_TRUE(ServesAWellBehavedClient(server));
}

// A connection cut mid-stream (the client sees UNAVAILABLE) and a client
// that cancels: the server logs and counts both as cancelled, never OK.
TEST(HostileProcess, CutAndCancelledStreamsAreCountedAsCancelledNotOk) {
  Server server("cut_streams");
  ASSERT_GT(server.port(), 0);
  TcpProxy proxy(server.port());
  ASSERT_GT(proxy.port(), 0);
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 1.0, 30.0, 9);
  constexpr int kCuts = 4;
  for (int round = 0; round < kCuts; ++round) {
    SCOPED_TRACE(absl::StrCat("cut ", round));
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    auto channel = grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", proxy.port()),
                                             grpc::InsecureChannelCredentials(), args);
    auto stub = v1::Refiner::NewStub(channel);
    grpc::ClientContext context;
    context.set_deadline(In(30));
    std::unique_ptr<Stream> stream = stub->Refine(&context);
    ASSERT_TRUE(stream->Write(BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman)));
    v1::RefineResponse response;
    ASSERT_TRUE(stream->Read(&response));
    for (int k = 0; k < 10; ++k) {
      ASSERT_TRUE(stream->Write(FrameRequest(frames[k])));
      ASSERT_TRUE(stream->Read(&response));
    }
    ASSERT_TRUE(server.ActiveSessionsBecome(1, absl::Seconds(10)));
    EXPECT_GE(proxy.Cut(), 1);
    while (stream->Read(&response)) {
    }
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::UNAVAILABLE);
    ASSERT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(20)));
  }
  {
    auto stub = v1::Refiner::NewStub(server.Channel());
    grpc::ClientContext context;
    context.set_deadline(In(30));
    std::unique_ptr<Stream> stream = stub->Refine(&context);
    ASSERT_TRUE(stream->Write(BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman)));
    v1::RefineResponse response;
    ASSERT_TRUE(stream->Read(&response));
    context.TryCancel();
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
    ASSERT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(20)));
  }
  EXPECT_EQ(server.Metric("mocap_sessions_total", "outcome=\"cancelled\"").value_or(0), kCuts + 1);
  EXPECT_EQ(server.Metric("mocap_sessions_total", "outcome=\"ok\"").value_or(0), 0);
  const std::string log = server.process().log();
  EXPECT_EQ(LinesWith(log, "\"event\":\"session_finished\"", "\"status\":\"OK\""), 0) << log;
  EXPECT_EQ(LinesWith(log, "\"event\":\"session_finished\"", "\"status\":\"CANCELLED\""), kCuts + 1)
      << log;
  // And a clean session is still OK.
  EXPECT_TRUE(ServesAWellBehavedClient(server));
  EXPECT_EQ(server.Metric("mocap_sessions_total", "outcome=\"ok\"").value_or(0), 1);
}

// 256 streams on one connection that never send SessionOpen held every
// session slot forever. With --open_timeout_s=1 they end DEADLINE_EXCEEDED,
// the slots come back, and a client on another connection is served; one
// connection holds at most --max_streams_per_connection of them at a time.
TEST(HostileProcess, SilentStreamsAreReclaimedAndCappedPerConnection) {
  Server server("silent_streams",
                {"--open_timeout_s=1", "--max_sessions=16", "--max_streams_per_connection=8"});
  ASSERT_GT(server.port(), 0);
  auto silent_stub = v1::Refiner::NewStub(server.Channel());
  constexpr int kSilent = 24;
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts(kSilent);
  std::vector<std::unique_ptr<Stream>> streams(kSilent);
  for (auto& context : contexts) {
    context = std::make_unique<grpc::ClientContext>();
    context->set_deadline(In(60));
  }
  // Opening a stream blocks while the connection has no free stream slot,
  // so they are opened on a thread of their own.
  std::thread opener([&] {
    for (int k = 0; k < kSilent; ++k) streams[k] = silent_stub->Refine(contexts[k].get());
  });
  // At most 8 of them are open on the server at any time (the rest wait on
  // the client), so 8 of 16 session slots stay free for others.
  ASSERT_TRUE(WaitUntil([&] { return server.Metric("mocap_active_sessions").value_or(0) > 0; },
                        absl::Seconds(10)));
  double most = 0;
  for (int k = 0; k < 20; ++k) {
    most = std::max(most, server.Metric("mocap_active_sessions").value_or(99));
    absl::SleepFor(absl::Milliseconds(50));
  }
  EXPECT_LE(most, 8);
  EXPECT_TRUE(ServesAWellBehavedClient(server));
  opener.join();
  // Every silent stream ends DEADLINE_EXCEEDED (the waiting ones once they
  // get a slot on the connection and then time out in turn).
  for (int k = 0; k < kSilent; ++k) {
    const grpc::Status status = streams[k]->Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << k;
    EXPECT_THAT(status.error_message(), HasSubstr("--open_timeout_s")) << k;
  }
  EXPECT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(10)));
  EXPECT_EQ(server.Metric("mocap_sessions_total", "outcome=\"deadline_exceeded\"").value_or(0),
            kSilent);
}

// A session that opened and then sends nothing, reading nothing: the idle
// timeout ends it, and it is counted DEADLINE_EXCEEDED.
TEST(HostileProcess, AnIdleSessionEndsAfterTheIdleTimeout) {
  Server server("idle_session", {"--idle_timeout_s=1"});
  ASSERT_GT(server.port(), 0);
  auto stub = v1::Refiner::NewStub(server.Channel());
  grpc::ClientContext context;
  context.set_deadline(In(30));
  std::unique_ptr<Stream> stream = stub->Refine(&context);
  ASSERT_TRUE(stream->Write(BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman)));
  v1::RefineResponse response;
  ASSERT_TRUE(stream->Read(&response));
  EXPECT_TRUE(response.has_opened());
  EXPECT_FALSE(stream->Read(&response));
  const grpc::Status status = stream->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
  EXPECT_THAT(status.error_message(), HasSubstr("--idle_timeout_s"));
  EXPECT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(10)));
}

// A client whose peer goes silent without closing (a half-open connection:
// the TCP relay between them drops every byte both ways from then on). With
// --keepalive_time_s=1 --keepalive_timeout_s=1 the server's HTTP/2 ping goes
// unanswered, it closes the connection and ends the session (CANCELLED), and
// the slot is free again. Nothing else would end it: the idle timeout is off
// (0) and neither TCP end is closed, so without the ping the session would be
// held until TCP gave up (hours). The wait is a bound, not a speed: 15 s
// against 1 s + 1 s.
TEST(HostileProcess, AHalfOpenPeerIsFoundByKeepaliveAndItsSessionEnds) {
  Server server("keepalive",
                {"--keepalive_time_s=1", "--keepalive_timeout_s=1", "--idle_timeout_s=0"});
  ASSERT_GT(server.port(), 0);
  TcpProxy proxy(server.port());
  ASSERT_GT(proxy.port(), 0);
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  auto channel = grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", proxy.port()),
                                           grpc::InsecureChannelCredentials(), args);
  auto stub = v1::Refiner::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(In(60));
  std::unique_ptr<Stream> stream = stub->Refine(&context);
  ASSERT_TRUE(stream->Write(BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman)));
  v1::RefineResponse response;
  ASSERT_TRUE(stream->Read(&response));
  ASSERT_TRUE(response.has_opened());
  for (const v1::Frame& frame : WalkFrames("lower6", 10.0 / 30.0, 30.0, 5)) {
    ASSERT_TRUE(stream->Write(FrameRequest(frame)));
    ASSERT_TRUE(stream->Read(&response));
  }
  ASSERT_TRUE(server.ActiveSessionsBecome(1, absl::Seconds(10)));
  proxy.BlackHole();

  EXPECT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(15))) << server.process().log();
  EXPECT_TRUE(WaitUntil(
      [&] {
        return LinesWith(server.process().log(), "\"event\":\"session_finished\"",
                         "\"status\":\"CANCELLED\"") == 1;
      },
      absl::Seconds(5)))
      << server.process().log();
  EXPECT_EQ(server.Metric("mocap_sessions_total", "outcome=\"cancelled\"").value_or(0), 1);
  EXPECT_EQ(proxy.connections_accepted(), 1);
  context.TryCancel();
  stream->Finish();
  // The slot is back: a client on its own connection is served.
  EXPECT_TRUE(ServesAWellBehavedClient(server));
}

// A TCP connection to 127.0.0.1:port that sends nothing (-1 if it failed).
int IdleConnection(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    if (fd >= 0) ::close(fd);
    return -1;
  }
  return fd;
}

// True while the server has not closed fd (nothing to read, no EOF).
bool StillOpen(int fd) {
  char byte = 0;
  const ssize_t got = ::recv(fd, &byte, 1, MSG_DONTWAIT | MSG_PEEK);
  return got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK);
}

// One idle TCP connection to /metrics held one-threaded civetweb's only
// worker for its 30 s request timeout, blocking every scrape. Now three idle
// connections are open while a scrape is answered (4 threads), and the
// idle ones are still open when it is: the scrape did not wait for them.
TEST(HostileProcess, IdleMetricsConnectionsDoNotBlockScrapes) {
  Server server("idle_metrics", {"--metrics_request_timeout_s=30"});
  ASSERT_GT(server.metrics_port(), 0);
  std::vector<int> idle;
  for (int k = 0; k < 3; ++k) idle.push_back(IdleConnection(server.metrics_port()));
  for (int fd : idle) ASSERT_GE(fd, 0);
  absl::SleepFor(absl::Milliseconds(200));  // civetweb's workers have taken them
  EXPECT_TRUE(server.Metric("mocap_active_sessions").has_value());
  for (int fd : idle) {
    EXPECT_TRUE(StillOpen(fd));
    ::close(fd);
  }
}

// A soft descriptor limit of 64 with a hard one of 4096: the server raises
// its soft limit to the hard one at start (and logs both), so 200 idle TCP
// connections do not exhaust it, and a client is served beside them.
TEST(HostileProcess, TheSoftDescriptorLimitIsRaisedAndManyIdleConnectionsDoNotStopAccepting) {
  Server server("nofile", {}, std::make_pair<uint64_t, uint64_t>(64, 4096));
  ASSERT_GT(server.port(), 0);
  const std::string log = server.process().log();
  EXPECT_EQ(LoggedInt(log, "file_descriptor_limit", "soft_before"), 64) << log;
  EXPECT_EQ(LoggedInt(log, "file_descriptor_limit", "soft"), 4096) << log;
  std::vector<int> idle;
  for (int k = 0; k < 200; ++k) idle.push_back(IdleConnection(server.port()));
  EXPECT_EQ(std::count(idle.begin(), idle.end(), -1), 0);
  EXPECT_TRUE(ServesAWellBehavedClient(server));
  for (int fd : idle) {
    if (fd >= 0) ::close(fd);
  }
  EXPECT_TRUE(ServesAWellBehavedClient(server));
  EXPECT_FALSE(absl::StrContains(server.process().log(), "listener_not_accepting"));
}

// More connections than a server of 64 descriptors has: the kernel
// completes the handshakes into the listen backlog, gRPC accepts until
// EMFILE, and health (asked on `health`, made before) must turn NOT_SERVING.
// Then the connections close and the descriptors come back (the accepted
// idle connections see EOF).
struct Flood {
  size_t connections = 0;
  int fds_flooded = 0;  // the server's open descriptors at the height of the flood
};
Flood FloodUntilNotServingThenClose(Server& server, const std::shared_ptr<grpc::Channel>& health) {
  std::vector<int> fds;
  for (int k = 0; k < 100; ++k) {
    const int fd = IdleConnection(server.port());
    if (fd >= 0) fds.push_back(fd);
  }
  EXPECT_GE(fds.size(), 64u);
  const bool not_serving = WaitUntil(
      [&] {
        return absl::StrContains(server.process().log(), "listener_not_accepting") &&
               HealthCheck(health, "").value_or(-1) == kNotServing;
      },
      absl::Seconds(20));
  EXPECT_TRUE(not_serving) << server.process().log();
  const Flood flood{fds.size(), server.OpenFds()};
  for (int fd : fds) ::close(fd);
  EXPECT_TRUE(
      WaitUntil([&] { return server.OpenFds() < flood.fds_flooded - 10; }, absl::Seconds(20)));
  return flood;
}

// A server out of descriptors (RLIMIT_NOFILE 64/64: nothing to raise the
// soft limit to) with its gRPC port flooded by idle TCP connections that
// never finish the handshake (held for --handshake_timeout_s=120): gRPC's
// accept fails with EMFILE, and the listener check (1 s apart) fails three
// times; health turns NOT_SERVING (asked on a connection made before the
// flood). Then the flood closes and the descriptors come back. gRPC 1.51
// ends its accept loop for good at the first EMFILE: the port still
// completes TCP connects (into the kernel's backlog) but nothing is ever
// accepted. The check used to take a completed connect for "accepting" and
// turned health SERVING again (listener_recovered) on a server no new client
// could reach; it now waits for the server's answer to the HTTP/2 preface.
// Either way health must tell the truth: SERVING again only if a new
// connection is served. Waits are bounds, not speeds.
TEST(HostileProcess, AListenerOutOfDescriptorsIsReportedNotServingWhileNewClientsAreNotServed) {
  Server server(
      "listener_stuck",
      {"--listener_check_interval_s=1", "--handshake_timeout_s=120", "--max_connection_idle_s=120"},
      std::make_pair<uint64_t, uint64_t>(64, 64));
  ASSERT_GT(server.port(), 0);
  EXPECT_EQ(LoggedInt(server.process().log(), "file_descriptor_limit", "soft"), 64);
  auto health = server.Channel();
  ASSERT_EQ(HealthCheck(health, "").value_or(-1), kServing);

  const Flood flood = FloodUntilNotServingThenClose(server, health);
  // Does a new connection get served? (A fresh channel: its own TCP connection.)
  const absl::StatusOr<int> fresh = HealthCheck(server.Channel(), "");
  absl::SleepFor(absl::Seconds(4));  // more than 3 check intervals after it
  const int reported = HealthCheck(health, "").value_or(-1);
  std::printf(
      "listener out of descriptors: %zu connections, server fds %d of 64 flooded, %d after; a new "
      "connection %s; health %d\n",
      flood.connections, flood.fds_flooded, server.OpenFds(),
      fresh.ok() ? "is served" : std::string(fresh.status().message()).c_str(), reported);
  if (fresh.ok()) {
    EXPECT_EQ(reported, kServing);
    EXPECT_TRUE(ServesAWellBehavedClient(server));
  } else {
    EXPECT_EQ(reported, kNotServing) << server.process().log();
    EXPECT_EQ(LinesWith(server.process().log(), "listener_recovered", ""), 0)
        << server.process().log();
  }
}

// The largest session the default limits admit (cmu21, `default`, 4.8 s of
// lag at 30 Hz: a 144-frame window, worst-case checkpoints of about 516 kB
// against --max_checkpoint_bytes 512 KiB, one every 64 frames) with clients
// that write and never read: the inbox, the outbox (in bytes), the HTTP/2
// window and the checkpoint limit bound what each pins. The goal is at most
// 4 MiB per admitted session: measured as the RSS growth of eight further
// stalled sessions once a first one has paid the process's one-off costs
// (the workers' malloc arenas, gRPC's buffers); about 3 MB each here, 6-7 MB
// with the 1 MiB checkpoints the message limit alone admitted
// (docs/reliability.md).
TEST(HostileProcess, TheLargestAdmittedSessionWithAStalledReaderIsBounded) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "ASan's quarantine and redzones make RSS meaningless";
#endif
  constexpr double rate = 30.0;
  constexpr uint32_t lag = 4800;
  {
    // The largest: its worst case fits 512 KiB, 100 ms more lag does not.
    server::Session::Options options;
    options.max_checkpoint_bytes = 512 << 10;
    server::Session largest(options);
    std::vector<v1::RefineResponse> out;
    ASSERT_TRUE(largest.Handle(BareOpenRequest("cmu21", rate, lag), 0, out).ok());
    std::printf("largest admitted session: worst-case checkpoint %lld bytes\n",
                static_cast<long long>(largest.WorstCaseCheckpointBytes()));
    server::Session longer(options);
    EXPECT_FALSE(longer.Handle(BareOpenRequest("cmu21", rate, lag + 100), 0, out).ok());
  }
  Server server("largest_stalled");
  ASSERT_GT(server.port(), 0);
  const int64_t rss_before_kb = server.RssKb();
  const std::vector<v1::Frame> walk = WalkFrames("cmu21", 2.0, rate, 31);
  // A stalled session: opens, then writes until its Write blocks (the
  // server has stopped reading) or kMaxFrames.
  constexpr int kMaxFrames = 20000;
  struct Stalled {
    grpc::ClientContext context;
    std::unique_ptr<Stream> stream;
    std::atomic<int> written{0};
    std::thread writer;
  };
  auto stall = [&](Stalled& s) {
    auto stub = v1::Refiner::NewStub(server.Channel());
    s.context.set_deadline(In(120));
    s.stream = stub->Refine(&s.context);
    ASSERT_TRUE(
        s.stream->Write(BareOpenRequest("cmu21", rate, lag, pipeline::Method::kDefault, 64)));
    v1::RefineResponse opened;
    ASSERT_TRUE(s.stream->Read(&opened));
    ASSERT_TRUE(opened.has_opened()) << s.stream->Finish().error_message();
    s.writer = std::thread([&s, &walk, rate] {
      for (int k = 0; k < kMaxFrames; ++k) {
        v1::Frame frame = walk[k % walk.size()];
        frame.set_sequence(k + 1);
        frame.set_capture_time_us(static_cast<int64_t>(1e6 / rate) * k);
        if (!s.stream->Write(FrameRequest(frame))) return;
        s.written.fetch_add(1);
      }
    });
  };
  // Until every writer has made no progress for a second.
  auto all_blocked = [&](std::vector<std::unique_ptr<Stalled>>& sessions) {
    int last = -1;
    return WaitUntil(
        [&] {
          int now = 0;
          for (auto& s : sessions) now += s->written.load();
          const bool still = now == last;
          last = now;
          absl::SleepFor(absl::Seconds(1));
          return still;
        },
        absl::Seconds(90));
  };
  // The first stalled session pays once for what any would (the workers'
  // malloc arenas, gRPC's buffers): it is the baseline.
  std::vector<std::unique_ptr<Stalled>> sessions;
  sessions.push_back(std::make_unique<Stalled>());
  stall(*sessions.back());
  ASSERT_TRUE(all_blocked(sessions));
  const int64_t rss_one_kb = server.RssKb();
  constexpr int kMore = 8;
  for (int k = 0; k < kMore; ++k) {
    sessions.push_back(std::make_unique<Stalled>());
    stall(*sessions.back());
  }
  EXPECT_TRUE(all_blocked(sessions));
  const int64_t rss_stalled_kb = server.RssKb();
  const int64_t per_session_kb = (rss_stalled_kb - rss_one_kb) / kMore;
  std::printf(
      "largest admitted session, stalled readers: blocked after %d frames each; RSS %lld kB "
      "before, %lld with one (+%lld), %lld with %d (+%lld kB per further session)\n",
      sessions.front()->written.load(), static_cast<long long>(rss_before_kb),
      static_cast<long long>(rss_one_kb), static_cast<long long>(rss_one_kb - rss_before_kb),
      static_cast<long long>(rss_stalled_kb), 1 + kMore, static_cast<long long>(per_session_kb));
  for (auto& s : sessions) EXPECT_LT(s->written.load(), kMaxFrames);
  EXPECT_LT(per_session_kb, 4 * 1024);
  for (auto& s : sessions) {
    s->context.TryCancel();
    if (s->writer.joinable()) s->writer.join();
    s->stream->Finish();
  }
  EXPECT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(20)));
}

// A client that sends its frames as fast as the server reads them (a
// stalled reader's first burst, an unpaced replay) against a frame-rate
// bound of 1 × its 30 Hz with a 1 s burst: at most 30 + 30 · t of its frames
// are served ahead of other sessions in the first t seconds
// (FrameRateBound's closed form), the rest after them
// (mocap_frames_over_rate_total). Nothing is lost: every result comes, the
// same as the in-process refiner's. A well-behaved client afterwards stays
// within its bound (5 frames, under the 30-frame burst).
TEST(HostileProcess, AClientSendingFasterThanItsRateIsServedAfterTheOthersAndLosesNothing) {
  Server server("rate_bound", {"--frame_rate_factor=1", "--frame_burst_s=1"});
  ASSERT_GT(server.port(), 0);
  auto stub = v1::Refiner::NewStub(server.Channel());
  const v1::RefineRequest open = BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman);
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 20.0, 30.0, 5);  // 600
  ASSERT_EQ(frames.size(), 600u);
  const absl::Time start = absl::Now();
  grpc::ClientContext context;
  context.set_deadline(In(120));
  std::unique_ptr<Stream> stream = stub->Refine(&context);
  std::vector<v1::RefineResponse> responses;
  std::thread reader([&] {
    v1::RefineResponse response;
    while (stream->Read(&response)) responses.push_back(response);
  });
  bool written = stream->Write(open);
  for (const v1::Frame& frame : frames) written = written && stream->Write(FrameRequest(frame));
  stream->WritesDone();
  reader.join();
  const grpc::Status status = stream->Finish();
  const double elapsed_s = absl::ToDoubleSeconds(absl::Now() - start);
  ASSERT_TRUE(written);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_TRUE(MatchesReference(responses, open.open(), frames));
  const double over = server.Metric("mocap_frames_over_rate_total").value_or(-1);
  std::printf(
      "600 frames as fast as possible at a bound of 30/s after 30: %.0f over the bound, "
      "%.2f s\n",
      over, elapsed_s);
  EXPECT_GE(over, 600.0 - (30.0 + 30.0 * elapsed_s) - 1.0);
  EXPECT_LE(over, 600.0 - 30.0);
  EXPECT_TRUE(ServesAWellBehavedClient(server));
  EXPECT_EQ(server.Metric("mocap_frames_over_rate_total").value_or(-1), over);
}

std::vector<std::string> Words(const std::string& text) {
  std::vector<std::string> words;
  std::istringstream in(text);
  for (std::string word; in >> word;) words.push_back(word);
  return words;
}

// `mocap-refine stream --as_fast_as_possible` replays a 10 s recording at
// 120 Hz (1200 frames) unpaced: against a tight bound (factor 1, a 0.1 s
// burst: at most 12 + 120 · t frames within it) most of its frames are over
// it, yet it finishes and writes the same file as against a server without
// a bound (--frame_rate_factor=0).
TEST(HostileProcess, AnUnpacedReplayFinishesWithTheSameOutputUnderATightRateBound) {
  Server bounded("rate_bound_cli", {"--frame_rate_factor=1", "--frame_burst_s=0.1"});
  Server unbounded("rate_unbounded_cli", {"--frame_rate_factor=0"});
  ASSERT_GT(bounded.port(), 0);
  ASSERT_GT(unbounded.port(), 0);
  const std::string dir = ::testing::TempDir();
  auto replay = [&](const Server& server, const std::string& name) {
    Process client(MOCAP_CLI_BINARY,
                   Words(absl::StrCat("stream --server ", server.address(),
                                      " --input synthetic:10 --method default --as_fast_as_possible"
                                      " --quiet --output ",
                                      dir, "/", name, ".csv")),
                   absl::StrCat(dir, "/", name, ".log"));
    EXPECT_TRUE(client.ExitedZero(absl::Seconds(120))) << client.log();
    return ReadFile(absl::StrCat(dir, "/", name, ".csv"));
  };
  const absl::Time start = absl::Now();
  const std::string under_bound = replay(bounded, "replay_bounded");
  const double elapsed_s = absl::ToDoubleSeconds(absl::Now() - start);
  const std::string without = replay(unbounded, "replay_unbounded");
  ASSERT_FALSE(without.empty());
  EXPECT_TRUE(under_bound == without) << "the outputs differ";
  const double over = bounded.Metric("mocap_frames_over_rate_total").value_or(-1);
  std::printf("unpaced replay of 1200 frames at 120 Hz, bound 120/s after 12: %.0f over, %.2f s\n",
              over, elapsed_s);
  EXPECT_GE(over, 1200.0 - (12.0 + 120.0 * elapsed_s) - 1.0);
  EXPECT_GT(over, 0.0);
  EXPECT_EQ(unbounded.Metric("mocap_frames_over_rate_total").value_or(-1), 0.0);
}

// All open sessions share --session_memory_budget_bytes, each charged what it
// can hold at worst (SessionCharge: three worst-case checkpoints, the inbox
// and outbox bounds, two HTTP/2 windows, the overhead). With a budget of two
// and a half of the largest sessions the defaults admit, two open, the third
// SessionOpen is RESOURCE_EXHAUSTED naming the budget, /metrics shows the two
// charges, and once one of them ends the third opens.
TEST(HostileProcess, SessionsBeyondTheMemoryBudgetAreRefusedAtOpenNamingIt) {
  int64_t charge = 0;
  {
    server::Session::Options options;
    options.max_checkpoint_bytes = 512 << 10;
    server::Session largest(options);
    std::vector<v1::RefineResponse> out;
    ASSERT_TRUE(largest.Handle(BareOpenRequest("cmu21", 30.0, 4800), 0, out).ok());
    charge =
        server::SessionCharge(largest.WorstCaseCheckpointBytes(), 256 << 10, 1 << 20, 64 << 10);
  }
  Server server("memory_budget", {absl::StrCat("--session_memory_budget_bytes=", charge * 5 / 2),
                                  "--inbox_bytes=262144", "--outbox_bytes=1048576",
                                  "--http2_stream_window_bytes=65536"});
  ASSERT_GT(server.port(), 0);
  struct HeldSession {
    grpc::ClientContext context;
    std::unique_ptr<Stream> stream;
  };
  auto stub = v1::Refiner::NewStub(server.Channel());
  std::vector<std::unique_ptr<HeldSession>> open;
  for (int k = 0; k < 2; ++k) {
    open.push_back(std::make_unique<HeldSession>());
    open.back()->context.set_deadline(In(60));
    open.back()->stream = stub->Refine(&open.back()->context);
    ASSERT_TRUE(open.back()->stream->Write(BareOpenRequest("cmu21", 30.0, 4800)));
    v1::RefineResponse opened;
    ASSERT_TRUE(open.back()->stream->Read(&opened));
    ASSERT_TRUE(opened.has_opened());
  }
  EXPECT_EQ(server.Metric("mocap_session_memory_bytes").value_or(-1), 2.0 * charge);
  const grpc::Status third = OpenOnce(*stub, BareOpenRequest("cmu21", 30.0, 4800), In(30));
  EXPECT_EQ(third.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << third.error_message();
  EXPECT_THAT(third.error_message(), HasSubstr("--session_memory_budget_bytes"));
  EXPECT_THAT(third.error_message(), HasSubstr(absl::StrCat(charge)));
  EXPECT_EQ(server.Metric("mocap_session_memory_bytes").value_or(-1), 2.0 * charge);
  // One ends: its charge comes back.
  open.front()->stream->WritesDone();
  v1::RefineResponse response;
  while (open.front()->stream->Read(&response)) {
  }
  EXPECT_TRUE(open.front()->stream->Finish().ok());
  EXPECT_TRUE(WaitUntil(
      [&] { return server.Metric("mocap_session_memory_bytes").value_or(-1) == 1.0 * charge; },
      absl::Seconds(10)));
  EXPECT_TRUE(OpenOnce(*stub, BareOpenRequest("cmu21", 30.0, 4800), In(30)).ok());
  open.back()->context.TryCancel();
  open.back()->stream->Finish();
  EXPECT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(20)));
  // The charge comes back when the session's objects go, just after gRPC's OnDone.
  EXPECT_TRUE(
      WaitUntil([&] { return server.Metric("mocap_session_memory_bytes").value_or(-1) == 0.0; },
                absl::Seconds(10)));
}

std::string FileText(const std::string& path) {
  std::ifstream file(path);
  return std::string(std::istreambuf_iterator<char>(file), {});
}

// A TLS channel to 127.0.0.1:port trusting ca (and presenting the client
// certificate when given), a connection of its own.
std::shared_ptr<grpc::Channel> TlsChannel(int port, const TestCertificates& certs,
                                          bool client_certificate) {
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = FileText(certs.ca_cert);
  if (client_certificate) {
    ssl.pem_cert_chain = FileText(certs.client_cert);
    ssl.pem_private_key = FileText(certs.client_key);
  }
  grpc::ChannelArguments arguments;
  arguments.SetSslTargetNameOverride("localhost");
  arguments.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", port), grpc::SslCredentials(ssl),
                                   arguments);
}

grpc::StatusCode Describe(const std::shared_ptr<grpc::Channel>& channel) {
  grpc::ClientContext context;
  context.set_deadline(In(5));
  v1::DescribeSkeletonsResponse response;
  return v1::Refiner::NewStub(channel)->DescribeSkeletons(&context, {}, &response).error_code();
}

// With TLS the listener check is a TLS handshake (listener_probe.h): on a
// healthy TLS and a mutual-TLS server it keeps health SERVING for several
// checks without gRPC logging a failed handshake; and the test of the plain
// port above, on a TLS port: out of descriptors, health turns NOT_SERVING
// (asked on the plaintext health port, connected before the flood), and
// after the flood health is SERVING again only if a new TLS client is served.
// (A bare connect, the check before with TLS, completes into the backlog of
// a listener gRPC no longer accepts on.)
TEST(HostileProcess, ATlsListenerIsCheckedByAHandshakeAndReportedNotServingWhenStuck) {
  absl::StatusOr<TestCertificates> certs =
      MakeTestCertificates(::testing::TempDir() + "/listener_tls");
  ASSERT_TRUE(certs.ok()) << certs.status();
  const std::vector<std::string> tls = {
      "--tls_cert=" + certs->server_cert, "--tls_key=" + certs->server_key,
      "--health_listen=127.0.0.1:0", "--listener_check_interval_s=1"};
  {
    std::vector<std::string> mutual = tls;
    mutual.push_back("--tls_client_ca=" + certs->ca_cert);
    Server healthy("listener_tls_ok", tls);
    Server mutual_tls("listener_mtls_ok", mutual);
    ASSERT_GT(healthy.port(), 0);
    ASSERT_GT(mutual_tls.port(), 0);
    absl::SleepFor(absl::Seconds(4));  // more than three checks
    for (Server* server : {&healthy, &mutual_tls}) {
      const std::string log = server->process().log();
      auto health = grpc::CreateChannel(
          absl::StrCat("127.0.0.1:", LoggedInt(log, "server_started", "health_port")),
          grpc::InsecureChannelCredentials());
      EXPECT_EQ(HealthCheck(health, "").value_or(-1), kServing) << log;
      EXPECT_FALSE(absl::StrContains(log, "listener_not_accepting")) << log;
      EXPECT_FALSE(absl::StrContains(log, "andshake failed")) << log;
    }
    EXPECT_EQ(Describe(TlsChannel(healthy.port(), *certs, false)), grpc::StatusCode::OK);
    EXPECT_EQ(Describe(TlsChannel(mutual_tls.port(), *certs, true)), grpc::StatusCode::OK);
  }

  std::vector<std::string> stuck_flags = tls;
  stuck_flags.push_back("--handshake_timeout_s=120");
  stuck_flags.push_back("--max_connection_idle_s=120");
  Server server("listener_stuck_tls", stuck_flags, std::make_pair<uint64_t, uint64_t>(64, 64));
  ASSERT_GT(server.port(), 0);
  auto health = grpc::CreateChannel(
      absl::StrCat("127.0.0.1:",
                   LoggedInt(server.process().log(), "server_started", "health_port")),
      grpc::InsecureChannelCredentials());
  ASSERT_EQ(HealthCheck(health, "").value_or(-1), kServing);
  const Flood flood = FloodUntilNotServingThenClose(server, health);
  const grpc::StatusCode fresh = Describe(TlsChannel(server.port(), *certs, false));
  absl::SleepFor(absl::Seconds(4));  // more than 3 check intervals after it
  const int reported = HealthCheck(health, "").value_or(-1);
  std::printf(
      "TLS listener out of descriptors: %zu connections, server fds %d flooded; a new TLS "
      "client: status %d; health %d\n",
      flood.connections, flood.fds_flooded, static_cast<int>(fresh), reported);
  if (fresh == grpc::StatusCode::OK) {
    EXPECT_EQ(reported, kServing);
  } else {
    EXPECT_EQ(reported, kNotServing) << server.process().log();
    EXPECT_EQ(LinesWith(server.process().log(), "listener_recovered", ""), 0)
        << server.process().log();
  }
}

// Opens a session resuming from `checkpoint`; the stream's end status (OK:
// it opened and was closed cleanly).
grpc::Status Resume(const Server& server, const std::string& checkpoint) {
  auto stub = v1::Refiner::NewStub(server.Channel());
  v1::RefineRequest open = BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman);
  open.mutable_open()->set_resume_checkpoint(checkpoint);
  return OpenOnce(*stub, open, In(30));
}

// Checkpoints carried an unkeyed checksum: a client could reseal a forged
// state (a pending input with sequence 2⁶⁴ − 1 and no frame pushed was never
// popped: memory and checkpoints grew without bound). With
// --checkpoint_key_file the servers' HMAC-SHA256 authenticates them: a
// replica with the same key resumes a real checkpoint, a resealed forgery is
// refused; and without a key the forgery is still refused by the field
// checks.
TEST(HostileProcess, ForgedCheckpointsAreRefusedWithAndWithoutAKey) {
  const std::string key_file = absl::StrCat(::testing::TempDir(), "/checkpoint.key");
  {
    std::FILE* file = std::fopen(key_file.c_str(), "w");
    ASSERT_NE(file, nullptr);
    std::fputs("0123456789abcdef0123456789abcdef-a-test-key\n", file);
    std::fclose(file);
  }
  const std::string key_flag = absl::StrCat("--checkpoint_key_file=", key_file);
  Server keyed("keyed_a", {key_flag});
  Server replica("keyed_b", {key_flag});
  Server unkeyed("unkeyed");
  ASSERT_GT(keyed.port(), 0);
  ASSERT_GT(replica.port(), 0);
  ASSERT_GT(unkeyed.port(), 0);
  EXPECT_TRUE(absl::StrContains(unkeyed.process().log(), "checkpoints_unauthenticated"));
  EXPECT_FALSE(absl::StrContains(keyed.process().log(), "checkpoints_unauthenticated"));

  // A real checkpoint of the keyed server resumes on its replica.
  std::string real;
  {
    auto stub = v1::Refiner::NewStub(keyed.Channel());
    grpc::ClientContext context;
    context.set_deadline(In(30));
    std::unique_ptr<Stream> stream = stub->Refine(&context);
    ASSERT_TRUE(stream->Write(BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman, 5)));
    for (const v1::Frame& frame : WalkFrames("lower6", 10.0 / 30.0, 30.0, 3)) {
      ASSERT_TRUE(stream->Write(FrameRequest(frame)));
    }
    stream->WritesDone();
    v1::RefineResponse response;
    while (stream->Read(&response)) {
      if (response.has_checkpoint()) real = response.checkpoint().state();
    }
    ASSERT_TRUE(stream->Finish().ok());
  }
  ASSERT_FALSE(real.empty());
  EXPECT_TRUE(Resume(replica, real).ok());
  const grpc::Status unkeyed_resume = Resume(unkeyed, real);
  EXPECT_EQ(unkeyed_resume.error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  // The forgery: a fresh session's state with a pending input 2⁶⁴ − 1,
  // resealed without the key (all a client can do).
  server::Session session(server::Session::Options{});
  std::vector<v1::RefineResponse> out;
  ASSERT_TRUE(
      session.Handle(BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman), 0, out).ok());
  out.clear();
  session.AppendCheckpoint(out);
  ASSERT_EQ(out.size(), 1u);
  absl::StatusOr<server::CheckpointState> state =
      server::DecodeCheckpointState(out[0].checkpoint().state());
  ASSERT_TRUE(state.ok()) << state.status();
  state->pending.push_back({std::numeric_limits<uint64_t>::max(), ""});
  const std::string forged = server::EncodeCheckpointState(*state);

  const grpc::Status on_keyed = Resume(keyed, forged);
  EXPECT_EQ(on_keyed.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(on_keyed.error_message(), HasSubstr("authentication failed"));
  const grpc::Status on_unkeyed = Resume(unkeyed, forged);
  EXPECT_EQ(on_unkeyed.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(on_unkeyed.error_message(), HasSubstr("lag-window inputs"));
  EXPECT_TRUE(ServesAWellBehavedClient(keyed));
  EXPECT_TRUE(ServesAWellBehavedClient(unkeyed));
}

}  // namespace
}  // namespace mocap::testing
