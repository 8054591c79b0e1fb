// mocap-echo-server (bench/echo_server.cc) as a process: a short
// `mocap-refine loadtest` against it answers every frame and reports the
// server's CPU per frame; bad input gets the real server's status codes;
// bad flags are refused before it listens.
#include <signal.h>
#include <unistd.h>

#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "grpcpp/client_context.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "gtest/gtest.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "tests/server/server_process.h"
#include "tests/testing/command_line.h"

#ifndef MOCAP_ECHO_SERVER_BINARY
#error "MOCAP_ECHO_SERVER_BINARY must name the mocap-echo-server executable"
#endif

namespace mocap::testing {
namespace {

namespace v1 = ::mocap::refine::v1;
using ::testing::HasSubstr;

// The number after "key": (the first occurrence), if any.
std::optional<double> NumberAt(const std::string& json, const std::string& key) {
  const std::regex pattern("\"" + key + "\": (-?[0-9.eE+-]+)");
  std::smatch match;
  if (!std::regex_search(json, match, pattern)) return std::nullopt;
  return std::stod(match[1]);
}

// The echo server on a free loopback port; it exits by itself after 60 s at
// the latest (--run_s), and is SIGKILLed when the Process goes.
class EchoServer {
 public:
  explicit EchoServer(const std::string& name, std::vector<std::string> extra_flags = {}) {
    std::vector<std::string> args = {"--listen=127.0.0.1:0", "--run_s=60"};
    args.insert(args.end(), extra_flags.begin(), extra_flags.end());
    process_ = std::make_unique<Process>(MOCAP_ECHO_SERVER_BINARY, std::move(args),
                                         ::testing::TempDir() + "/echo_" + name + ".log");
    WaitUntil(
        [this] {
          port_ = LoggedInt(process_->log(), "echo_server_started", "port");
          return port_ > 0;
        },
        absl::Seconds(10));
  }
  int port() const { return port_; }
  std::string address() const { return absl::StrCat("127.0.0.1:", port_); }
  Process& process() { return *process_; }

 private:
  std::unique_ptr<Process> process_;
  int port_ = 0;
};

TEST(EchoServer, AnswersEveryFrameOfALoadtestAndReportsItsCpuPerFrame) {
  EchoServer echo("loadtest");
  ASSERT_GT(echo.port(), 0) << echo.process().log();
  const std::string dir = ::testing::TempDir();
  const std::string json_path = dir + "/echo_loadtest.json";
  ASSERT_EQ(RunCli(absl::StrCat("loadtest --server ", echo.address(),
                                " --input synthetic:4 --rate 30 --sessions 20 --ramp_s 0.5"
                                " --duration_s 3 --quiet --server_pid ",
                                echo.process().pid(), " --json ", json_path),
                   dir + "/echo_loadtest.out"),
            0)
      << ReadWholeFile(dir + "/echo_loadtest.out.err");
  const std::string json = ReadWholeFile(json_path);
  EXPECT_EQ(NumberAt(json, "sessions_admitted"), 20.0);
  EXPECT_EQ(NumberAt(json, "OK"), 20.0);  // status_codes: every session closed OK
  EXPECT_EQ(NumberAt(json, "frames_lost"), 0.0);
  EXPECT_EQ(NumberAt(json, "frames_unexpected"), 0.0);
  EXPECT_EQ(NumberAt(json, "reconnects"), 0.0);  // no break: no checkpoint needed
  // 20 sessions at 30 Hz for at least the 3 s after the ramp: ≥ 20·90
  // frames sent, every one answered.
  const std::optional<double> sent = NumberAt(json, "frames_sent");
  ASSERT_TRUE(sent.has_value());
  EXPECT_GE(*sent, 1800.0);
  EXPECT_EQ(NumberAt(json, "frames_received"), sent);
  // Nothing is refined: the results say 0 µs of processing.
  EXPECT_THAT(json, HasSubstr("\"server_processing_us\": {\"p50\": 0, \"p99\": 0}"));
  // The server's CPU over the window / the ≥ 1800 frames answered in it:
  // present, and above 0 (gRPC's work for that many frames is more than
  // the 10 ms of one /proc clock tick).
  const std::optional<double> per_frame = NumberAt(json, "server_cpu_us_per_frame");
  ASSERT_TRUE(per_frame.has_value()) << json;
  EXPECT_GT(*per_frame, 0.0);

  echo.process().Signal(SIGTERM);
  EXPECT_TRUE(echo.process().ExitedZero(absl::Seconds(5)));
  EXPECT_THAT(echo.process().log(), HasSubstr("\"reason\":\"signal\""));
}

// One stream: writes `requests`, half-closes, reads everything; the status.
grpc::Status Stream(const std::string& address, const std::vector<v1::RefineRequest>& requests,
                    std::vector<v1::RefineResponse>* responses) {
  auto stub =
      v1::Refiner::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto stream = stub->Refine(&context);
  for (const v1::RefineRequest& request : requests) {
    if (!stream->Write(request)) break;
  }
  stream->WritesDone();
  v1::RefineResponse response;
  while (stream->Read(&response)) responses->push_back(response);
  return stream->Finish();
}

v1::RefineRequest Open(const std::string& skeleton) {
  v1::RefineRequest request;
  request.mutable_open()->set_skeleton(skeleton);
  request.mutable_open()->set_method(v1::METHOD_DEFAULT);
  return request;
}

v1::RefineRequest Frame(uint64_t sequence, int positions) {
  v1::RefineRequest request;
  request.mutable_frame()->set_sequence(sequence);
  request.mutable_frame()->set_capture_time_us(static_cast<int64_t>(sequence) * 33333);
  for (int i = 0; i < positions; ++i) request.mutable_frame()->add_positions_m(0.1f);
  return request;
}

TEST(EchoServer, AnswersLikeTheRealServerAndRefusesWhatItRefuses) {
  EchoServer echo("statuses", {"--max_sessions=1"});
  ASSERT_GT(echo.port(), 0) << echo.process().log();

  // lower6: 6 joints, 18 positions. Frames 1, 2, a duplicate 2, then 3:
  // SessionOpened, three results of the real server's shape, the summary.
  std::vector<v1::RefineResponse> responses;
  grpc::Status status =
      Stream(echo.address(),
             {Open("lower6"), Frame(1, 18), Frame(2, 18), Frame(2, 18), Frame(3, 18)}, &responses);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(responses.size(), 5u);
  ASSERT_TRUE(responses[0].has_opened());
  EXPECT_EQ(responses[0].opened().skeleton().name(), "lower6");
  EXPECT_EQ(responses[0].opened().checkpoint_interval_frames(), 0u);  // it sends none
  const v1::SkeletonDescription& skeleton = responses[0].opened().skeleton();
  for (int i = 1; i <= 3; ++i) {
    ASSERT_TRUE(responses[i].has_result()) << i;
    const v1::RefinedFrame& result = responses[i].result();
    EXPECT_EQ(result.sequence(), static_cast<uint64_t>(i));
    EXPECT_EQ(result.capture_time_us(), i * 33333);
    EXPECT_EQ(result.positions_m_size(), 18);
    EXPECT_EQ(result.position_sigma_m_size(), 6);
    EXPECT_EQ(result.joint_observed_size(), 6);
    EXPECT_EQ(result.bone_lengths_m_size(), skeleton.bones_size());
    EXPECT_EQ(result.angles_deg_size(), skeleton.angle_names_size());
  }
  ASSERT_TRUE(responses[4].has_summary());
  EXPECT_EQ(responses[4].summary().frames_received(), 4u);
  EXPECT_EQ(responses[4].summary().frames_refined(), 3u);
  EXPECT_EQ(responses[4].summary().duplicates_ignored(), 1u);

  responses.clear();
  status = Stream(echo.address(), {Frame(1, 18)}, &responses);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  status = Stream(echo.address(), {Open("no_such_skeleton")}, &responses);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  status = Stream(echo.address(), {Open("lower6"), Frame(1, 17)}, &responses);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("frame 1"));
  status = Stream(echo.address(), {Open("lower6"), Open("lower6")}, &responses);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);

  // --max_sessions 1: a second stream while one is open is refused.
  auto stub =
      v1::Refiner::NewStub(grpc::CreateChannel(echo.address(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext held_context;
  auto held = stub->Refine(&held_context);
  ASSERT_TRUE(held->Write(Open("lower6")));
  v1::RefineResponse opened;
  ASSERT_TRUE(held->Read(&opened));  // open now
  status = Stream(echo.address(), {Open("lower6")}, &responses);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  held->WritesDone();
  while (held->Read(&opened)) {
  }
  EXPECT_TRUE(held->Finish().ok());
}

TEST(EchoServer, RefusesBadFlagsBeforeListening) {
  const std::string out = ::testing::TempDir() + "/echo_flags.out";
  const std::string binary = MOCAP_ECHO_SERVER_BINARY;
  for (const auto& [flags, message] : std::vector<std::pair<std::string, std::string>>{
           {"--listen=10.0.0.1:50061", "this machine only"},
           {"--listen=127.0.0.1:99999", "0-65535"},
           {"--listen=127.0.0.1", "HOST:PORT"},
           {"--listen=127.0.0.1:0 --max_sessions=0", "--max_sessions: must be in [1, 5000]"},
           {"--listen=127.0.0.1:0 --run_s=0", "--run_s: must be in (0, 86400]"},
           {"--listen=127.0.0.1:0 --http2_stream_window_bytes=0", "must be positive"}}) {
    EXPECT_EQ(RunCaptured(binary + " " + flags, out), 2) << flags;
    EXPECT_THAT(ReadWholeFile(out + ".err"), HasSubstr(message)) << flags;
  }
}

}  // namespace
}  // namespace mocap::testing
