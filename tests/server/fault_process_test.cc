// Faults against a real mocap-refine-server process on loopback (issue 8):
// clients SIGKILLed mid-stream, a client that stops reading, a deadline that
// expires mid-stream, and a connection cut by a TCP proxy under a resuming
// `mocap-refine stream`. Everything is observed from outside: /metrics,
// /proc/<pid> of the server, gRPC statuses and the CLI's output files. Waits
// are bounded and generous; nothing asserts on speed.
#include <dirent.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "grpcpp/client_context.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/channel_arguments.h"
#include "gtest/gtest.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "proto/wire/session_config.h"
#include "tests/server/grpc_probe.h"
#include "tests/server/server_process.h"
#include "tests/server/tcp_proxy.h"
#include "tests/server/test_server.h"

#ifndef MOCAP_SERVER_BINARY
#error "MOCAP_SERVER_BINARY must name the mocap-refine-server executable"
#endif
#ifndef MOCAP_CLI_BINARY
#error "MOCAP_CLI_BINARY must name the mocap-refine executable"
#endif

namespace mocap::testing {
namespace {

// Under AddressSanitizer freed memory sits in a quarantine (up to 256 MB) and
// every allocation carries redzones, so the server's RSS says nothing about
// what it holds: the memory bounds below are checked in the plain builds only
// (the fd counts and the metrics stay checked everywhere).
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kRssIsMeaningful = false;
#else
constexpr bool kRssIsMeaningful = true;
#endif

using Stream = grpc::ClientReaderWriter<v1::RefineRequest, v1::RefineResponse>;

std::vector<std::string> Words(const std::string& text) {
  std::vector<std::string> words;
  std::istringstream in(text);
  for (std::string word; in >> word;) words.push_back(word);
  return words;
}

// Writes the frame and reads until its result (checkpoints in between are
// skipped); false if the stream broke first.
bool RoundTrip(Stream& stream, const v1::Frame& frame, v1::RefinedFrame& result) {
  if (!stream.Write(FrameRequest(frame))) return false;
  v1::RefineResponse response;
  while (stream.Read(&response)) {
    if (response.has_result()) {
      result = response.result();
      return true;
    }
  }
  return false;
}

// Six `mocap-refine stream` clients, one after the other, each SIGKILLed
// while frames flow: each time the server sees the broken stream, frees the
// session (mocap_active_sessions back to 0) and keeps no descriptor or
// memory of it.
TEST(FaultProcess, ClientsKilledMidStreamLeaveNoSessionAndNoLeak) {
  Server server("killed_clients");
  ASSERT_GT(server.port(), 0);
  constexpr int kRounds = 6;
  int fds_after_first = 0;
  int64_t rss_after_first_kb = 0;
  for (int round = 0; round < kRounds; ++round) {
    SCOPED_TRACE(absl::StrCat("round ", round));
    const double frames_before = server.Metric("mocap_frames_total").value_or(0);
    // A paced 20 s stream: it is always mid-stream when killed.
    Process client(MOCAP_CLI_BINARY,
                   Words(absl::StrCat("stream --server ", server.address(),
                                      " --input synthetic:20 --rate 30 --method kf --quiet"
                                      " --output ",
                                      ::testing::TempDir(), "/fault_killed.csv")),
                   absl::StrCat(::testing::TempDir(), "/fault_killed_client.log"));
    ASSERT_TRUE(server.ActiveSessionsBecome(1, absl::Seconds(20))) << client.log();
    ASSERT_TRUE(WaitUntil(
        [&] { return server.Metric("mocap_frames_total").value_or(0) >= frames_before + 5; },
        absl::Seconds(20)));
    client.Signal(SIGKILL);
    ASSERT_TRUE(client.Wait(absl::Seconds(10)).has_value());
    EXPECT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(10)))
        << "active sessions: " << server.Metric("mocap_active_sessions").value_or(-1);
    if (round == 0) {
      fds_after_first = server.OpenFds();
      rss_after_first_kb = server.RssKb();
    }
  }
  // A leaked connection would keep its socket (at least one fd per kill: 5
  // here); grpc may keep a few descriptors of its own around.
  const int fds_after_last = server.OpenFds();
  const int64_t rss_after_last_kb = server.RssKb();
  std::printf("server after kill 1: %d fds, %lld kB RSS; after kill %d: %d fds, %lld kB RSS\n",
              fds_after_first, static_cast<long long>(rss_after_first_kb), kRounds, fds_after_last,
              static_cast<long long>(rss_after_last_kb));
  EXPECT_GT(fds_after_first, 0);
  EXPECT_LE(fds_after_last, fds_after_first + 2);
  // RSS: a coarse bound (16 MB over 5 more sessions, far above allocator
  // noise); a leaked session of tens of kB would not reach it, the fd count
  // and the active-sessions gauge are the sharp checks.
  if (kRssIsMeaningful) {
    EXPECT_LT(rss_after_last_kb, rss_after_first_kb + 16 * 1024);
  }
  // The server still serves, and the metric counted every killed session.
  EXPECT_GE(server.Metric("mocap_sessions_total").value_or(0), kRounds);
  auto stub = v1::Refiner::NewStub(server.Channel());
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  std::unique_ptr<Stream> stream = stub->Refine(&context);
  ASSERT_TRUE(stream->Write(OpenRequest("lower6", "kf")));
  v1::RefineResponse opened;
  ASSERT_TRUE(stream->Read(&opened));
  EXPECT_TRUE(opened.has_opened());
}

// A client that opens, writes as fast as it can and never reads. The
// server's buffers are bounded (inbox and outbox of 16 here): the worker
// pauses, reading stops, and flow control blocks the client's writes long
// before it has written everything, while the server's memory stays put. A
// second session on the same server gets exactly the in-process refiner's
// results meanwhile.
TEST(FaultProcess, AClientThatStopsReadingIsBoundedAndOthersAreUnaffected) {
  Server server("stalled_reader", {"--inbox_frames=16", "--outbox_messages=16"});
  ASSERT_GT(server.port(), 0);
  auto stub = v1::Refiner::NewStub(server.Channel());
  auto other_stub = v1::Refiner::NewStub(server.Channel());
  const std::vector<v1::Frame> walk = WalkFrames("cmu21", 2.0, 30.0, 11);
  ASSERT_FALSE(walk.empty());

  // The stalled client: open, read SessionOpened, then write only.
  grpc::ClientContext stalled_context;
  stalled_context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
  std::unique_ptr<Stream> stalled = stub->Refine(&stalled_context);
  ASSERT_TRUE(stalled->Write(OpenRequest("cmu21", "kf")));
  v1::RefineResponse opened;
  ASSERT_TRUE(stalled->Read(&opened));
  ASSERT_TRUE(opened.has_opened());
  const int64_t rss_before_kb = server.RssKb();
  // 200 000 cmu21 frames are about 60 MB of requests and more of results:
  // far more than the bounded buffers and the transport windows hold.
  constexpr int kMaxFrames = 200000;
  std::atomic<int> written{0};
  std::thread writer([&] {
    for (int k = 0; k < kMaxFrames; ++k) {
      v1::Frame frame = walk[k % walk.size()];
      frame.set_sequence(k + 1);
      frame.set_capture_time_us(33333LL * k);
      if (!stalled->Write(FrameRequest(frame))) return;
      written.fetch_add(1);
    }
  });
  // Stalled = no write completed for a whole second.
  int last = -1;
  const bool blocked = WaitUntil(
      [&] {
        const int now = written.load();
        const bool still = now == last;
        last = now;
        absl::SleepFor(absl::Seconds(1));
        return still && now < kMaxFrames;
      },
      absl::Seconds(60));
  const int written_when_blocked = written.load();
  const int64_t rss_stalled_kb = server.RssKb();
  std::printf("stalled client: writes blocked after %d frames; server RSS %lld -> %lld kB\n",
              written_when_blocked, static_cast<long long>(rss_before_kb),
              static_cast<long long>(rss_stalled_kb));
  EXPECT_TRUE(blocked) << "the client wrote all " << written.load()
                       << " frames: nothing pushed back";
  EXPECT_LT(written_when_blocked, kMaxFrames);
  // The server holds at most 16 + 16 messages of this session plus what the
  // HTTP/2 windows let through; 64 MB would be 10 000s of frames.
  if (kRssIsMeaningful) {
    EXPECT_LT(rss_stalled_kb, rss_before_kb + 64 * 1024);
  }

  // Another session meanwhile: every result, bit-identical to the refiner's.
  const std::vector<v1::Frame> frames = WalkFrames("cmu21", 1.0, 30.0, 12);
  const v1::RefineRequest open = OpenRequest("cmu21", "kf");
  const std::vector<v1::RefinedFrame> expected = ReferenceResults(open.open(), frames, {});
  ASSERT_EQ(expected.size(), frames.size());
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  std::unique_ptr<Stream> other = other_stub->Refine(&context);
  ASSERT_TRUE(other->Write(open));
  ASSERT_TRUE(other->Read(&opened));
  ASSERT_TRUE(opened.has_opened());
  std::vector<double> round_trip_ms;
  for (size_t k = 0; k < frames.size(); ++k) {
    const absl::Time sent = absl::Now();
    v1::RefinedFrame result;
    ASSERT_TRUE(RoundTrip(*other, frames[k], result)) << k;
    round_trip_ms.push_back(absl::ToDoubleMilliseconds(absl::Now() - sent));
    EXPECT_TRUE(SameRefinedValues(result, expected[k])) << k;
  }
  ASSERT_TRUE(other->WritesDone());
  v1::RefineResponse response;
  while (other->Read(&response)) {
  }
  const grpc::Status other_status = other->Finish();
  EXPECT_TRUE(other_status.ok()) << other_status.error_message();
  std::sort(round_trip_ms.begin(), round_trip_ms.end());
  std::printf("other session beside the stalled one: round trip median %.2f ms, max %.2f ms\n",
              round_trip_ms[round_trip_ms.size() / 2], round_trip_ms.back());

  // The stalled client is still held (nothing of it was dropped or refined
  // past the bound) until it goes away; then its session is freed.
  EXPECT_EQ(written.load(), written_when_blocked);
  stalled_context.TryCancel();
  writer.join();
  EXPECT_EQ(stalled->Finish().error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(10)))
      << "active sessions: " << server.Metric("mocap_active_sessions").value_or(-1);
}

// A client deadline that passes while the stream is open (frames sent,
// results read, then nothing): DEADLINE_EXCEEDED for the client, the session
// freed on the server, which goes on serving.
TEST(FaultProcess, ADeadlineExpiringMidStreamEndsAndFreesTheSession) {
  Server server("deadline");
  ASSERT_GT(server.port(), 0);
  auto stub = v1::Refiner::NewStub(server.Channel());
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 0.5, 30.0, 13);
  grpc::ClientContext context;
  const absl::Time start = absl::Now();
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(1500));
  std::unique_ptr<Stream> stream = stub->Refine(&context);
  ASSERT_TRUE(stream->Write(OpenRequest("lower6", "kf")));
  v1::RefineResponse response;
  if (!stream->Read(&response)) {
    const grpc::Status refused = stream->Finish();
    FAIL() << "no SessionOpened: " << refused.error_code() << " " << refused.error_message();
  }
  ASSERT_TRUE(response.has_opened());
  for (int k = 0; k < 5; ++k) {
    v1::RefinedFrame result;
    ASSERT_TRUE(RoundTrip(*stream, frames[k], result)) << k;
  }
  EXPECT_EQ(server.Metric("mocap_active_sessions").value_or(-1), 1.0);
  // Mid-stream, idle: the next read ends when the deadline passes.
  EXPECT_FALSE(stream->Read(&response));
  const grpc::Status status = stream->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
  EXPECT_GE(absl::Now() - start, absl::Milliseconds(1400));
  EXPECT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(10)))
      << "active sessions: " << server.Metric("mocap_active_sessions").value_or(-1);

  grpc::ClientContext next_context;
  next_context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  std::unique_ptr<Stream> next = stub->Refine(&next_context);
  ASSERT_TRUE(next->Write(OpenRequest("lower6", "kf")));
  ASSERT_TRUE(next->Read(&response));
  EXPECT_TRUE(response.has_opened());
}

// A paced `mocap-refine stream` through a TCP proxy that cuts every
// connection twice mid-stream: the client reconnects through the proxy,
// resumes from its checkpoint, and writes the files of a run nothing cut,
// byte for byte.
TEST(FaultProcess, AConnectionCutByAProxyResumesWithIdenticalOutput) {
  Server server("proxy");
  ASSERT_GT(server.port(), 0);
  const std::string dir = ::testing::TempDir();
  const auto args = [&](const std::string& address, const std::string& out) {
    return Words(absl::StrCat(
        "stream --server ", address,
        " --input synthetic:2 --rate 30 --noise dmocap --seed 5 --method default --lag_ms 200",
        " --checkpoint_interval_frames 10 --connect_timeout_s 2 --quiet --output ", dir, "/", out,
        ".csv --angles_output ", dir, "/", out, "_angles.csv"));
  };
  {
    std::vector<std::string> reference = args(server.address(), "fault_proxy_ref");
    reference.push_back("--as_fast_as_possible");
    Process client(MOCAP_CLI_BINARY, reference, dir + "/fault_proxy_ref.out");
    ASSERT_TRUE(client.ExitedZero(absl::Seconds(60))) << client.log();
  }
  const double frames_before = server.Metric("mocap_frames_total").value_or(0);
  TcpProxy proxy(server.port());
  ASSERT_GT(proxy.port(), 0);
  Process client(MOCAP_CLI_BINARY,
                 args(absl::StrCat("127.0.0.1:", proxy.port()), "fault_proxy_cut"),
                 dir + "/fault_proxy_cut.out");
  // The paced stream lasts 2 s (60 frames): cut after about 15 and 35
  // frames, each time while frames flow through the current connection.
  int cuts = 0;
  for (const double frames_at_least : {15.0, 35.0}) {
    ASSERT_TRUE(WaitUntil(
        [&] {
          return server.Metric("mocap_frames_total").value_or(0) >= frames_before + frames_at_least;
        },
        absl::Seconds(30)))
        << client.log();
    cuts += proxy.Cut();
  }
  ASSERT_TRUE(client.ExitedZero(absl::Seconds(60))) << client.log();
  EXPECT_GE(cuts, 2);
  EXPECT_GE(proxy.connections_accepted(), 3);
  EXPECT_THAT(client.log(), ::testing::HasSubstr("time(s) from checkpoints"));
  for (const std::string suffix : {".csv", "_angles.csv"}) {
    const std::string expected = ReadFile(dir + "/fault_proxy_ref" + suffix);
    ASSERT_FALSE(expected.empty()) << suffix;
    EXPECT_TRUE(ReadFile(dir + "/fault_proxy_cut" + suffix) == expected) << suffix;
  }
  EXPECT_TRUE(server.ActiveSessionsBecome(0, absl::Seconds(10)));
}

}  // namespace
}  // namespace mocap::testing
