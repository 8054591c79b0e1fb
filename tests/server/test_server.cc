#include "tests/server/test_server.h"

#include <sys/stat.h>

#include <cstdlib>
#include <cstring>
#include <random>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "core/pipeline/refiner.h"
#include "core/synth/walk.h"
#include "grpcpp/client_context.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "proto/wire/frame_conversion.h"

namespace mocap::testing {

std::optional<int> TestCompletionQueueThreads() {
  const char* value = std::getenv("MOCAP_TEST_COMPLETION_QUEUE_THREADS");
  int threads = 0;
  if (value == nullptr || !absl::SimpleAtoi(value, &threads) || threads < 0) return std::nullopt;
  return threads;
}

namespace {

// The copies' own TempDir (test_server.h): gtest reads TEST_TMPDIR at each
// TempDir() call.
const bool kSeparateTempDir = [] {
  const std::optional<int> threads = TestCompletionQueueThreads();
  if (!threads.has_value()) return false;
  const char* base = std::getenv("TEST_TMPDIR");
  const std::string dir = absl::StrCat(base != nullptr && base[0] != '\0' ? base : "/tmp",
                                       "/mocap-completion-queue-", *threads, "/");
  ::mkdir(dir.c_str(), 0700);
  ::setenv("TEST_TMPDIR", dir.c_str(), /*overwrite=*/1);
  return true;
}();

}  // namespace

v1::RefineRequest OpenRequest(const std::string& skeleton, const std::string& method_name,
                              int lag_ms, uint32_t checkpoint_interval_frames) {
  absl::StatusOr<pipeline::MethodChoice> choice = pipeline::ParseMethodName(method_name);
  EXPECT_TRUE(choice.ok()) << choice.status();
  pipeline::Options options;
  if (choice.ok()) {
    options.method = choice->method;
    options.bone_lengths = choice->bone_lengths;
  }
  options.lag_ms = lag_ms;
  return OpenRequest(wire::SessionOpenToProto(skeleton, options, checkpoint_interval_frames));
}

v1::RefineRequest BareOpenRequest(const std::string& skeleton, double rate_hz, uint32_t lag_ms,
                                  pipeline::Method method, uint32_t checkpoint_interval_frames) {
  v1::RefineRequest request;
  v1::SessionOpen* open = request.mutable_open();
  open->set_skeleton(skeleton);
  open->set_method(wire::MethodToProto(method));
  open->set_nominal_rate_hz(rate_hz);
  open->set_lag_ms(lag_ms);
  open->set_checkpoint_interval_frames(checkpoint_interval_frames);
  return request;
}

grpc::Status OpenOnce(v1::Refiner::Stub& stub, const v1::RefineRequest& open,
                      std::chrono::system_clock::time_point deadline) {
  grpc::ClientContext context;
  context.set_deadline(deadline);
  std::unique_ptr<grpc::ClientReaderWriter<v1::RefineRequest, v1::RefineResponse>> stream =
      stub.Refine(&context);
  stream->Write(open);
  stream->WritesDone();
  v1::RefineResponse response;
  while (stream->Read(&response)) {
  }
  return stream->Finish();
}

TestServer::TestServer()
    : logger_([this](const std::string& line) {
        absl::MutexLock lock(&mutex_);
        lines_.push_back(line);
      }) {}

TestServer::~TestServer() {
  if (server_ != nullptr) server_->Drain();
}

absl::StatusOr<std::unique_ptr<TestServer>> TestServer::Start(server::ServerOptions options) {
  options.listen_address = "127.0.0.1:0";
  if (const std::optional<int> threads = TestCompletionQueueThreads(); threads.has_value()) {
    options.completion_queue_threads = *threads;
  }
  std::unique_ptr<TestServer> test_server(new TestServer());
  absl::StatusOr<std::unique_ptr<server::RefinerServer>> server =
      server::RefinerServer::Start(options, &test_server->logger_);
  if (!server.ok()) return server.status();
  test_server->server_ = *std::move(server);
  return test_server;
}

std::string TestServer::address() const { return absl::StrCat("127.0.0.1:", server_->port()); }

std::shared_ptr<grpc::Channel> TestServer::Channel() const {
  return grpc::CreateChannel(address(), grpc::InsecureChannelCredentials());
}

std::vector<std::string> TestServer::log_lines() {
  absl::MutexLock lock(&mutex_);
  return lines_;
}

void DrainOnceOpen(TestServer& server, int sessions) {
  const absl::Time deadline = absl::Now() + absl::Seconds(20);
  while (server.server().active_sessions() < sessions && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(5));
  }
  EXPECT_EQ(server.server().active_sessions(), sessions);
  absl::SleepFor(absl::Milliseconds(300));  // some frames flow first
  server.server().Drain();
}

std::vector<v1::Frame> WalkFrames(const std::string& skeleton, double duration_s, double rate_hz,
                                  uint64_t seed) {
  synth::WalkOptions walk;
  walk.skeleton = skeleton;
  walk.duration_s = duration_s;
  walk.rate_hz = rate_hz;
  walk.seed = seed;
  absl::StatusOr<motion::Recording> recording = synth::Walk(walk);
  EXPECT_TRUE(recording.ok()) << recording.status();
  std::vector<v1::Frame> frames;
  if (!recording.ok()) return frames;
  std::mt19937_64 engine(seed);
  std::normal_distribution<double> noise_m(0.0, 0.02);
  uint64_t sequence = 1;
  for (motion::Frame frame : recording->frames) {
    for (Eigen::Index j = 0; j < frame.positions_m.cols(); ++j) {
      for (int axis = 0; axis < 3; ++axis) frame.positions_m(axis, j) += noise_m(engine);
    }
    frames.push_back(wire::FrameToProto(sequence++, frame));
  }
  return frames;
}

std::vector<v1::RefinedFrame> ReferenceResults(const v1::SessionOpen& open,
                                               const std::vector<v1::Frame>& frames,
                                               const wire::OpenDefaults& defaults) {
  std::vector<v1::RefinedFrame> results;
  absl::StatusOr<wire::SessionConfig> config = wire::SessionConfigFromProto(open, defaults);
  EXPECT_TRUE(config.ok()) << config.status();
  if (!config.ok()) return results;
  absl::StatusOr<pipeline::Refiner> refiner =
      pipeline::Refiner::Create(config->skeleton, config->options);
  EXPECT_TRUE(refiner.ok()) << refiner.status();
  if (!refiner.ok()) return results;
  std::vector<pipeline::RefinedFrame> refined;
  for (const v1::Frame& frame : frames) {
    absl::StatusOr<wire::DecodedFrame> decoded =
        wire::FrameFromProto(frame, config->skeleton.joint_count(), wire::FrameLimits{});
    EXPECT_TRUE(decoded.ok()) << decoded.status();
    if (!decoded.ok()) return results;
    EXPECT_TRUE(refiner->Push(frame.sequence(), decoded->frame, refined).ok());
  }
  refiner->Flush(refined);
  for (const pipeline::RefinedFrame& frame : refined) {
    wire::RefinedFrameToProto(frame, &results.emplace_back());
  }
  return results;
}

namespace {

::testing::AssertionResult SameFloats(const char* what,
                                      const google::protobuf::RepeatedField<float>& actual,
                                      const google::protobuf::RepeatedField<float>& expected) {
  if (actual.size() != expected.size()) {
    return ::testing::AssertionFailure()
           << what << ": " << actual.size() << " values, expected " << expected.size();
  }
  for (int i = 0; i < actual.size(); ++i) {
    uint32_t a = 0;
    uint32_t b = 0;
    std::memcpy(&a, &actual[i], sizeof(a));
    std::memcpy(&b, &expected[i], sizeof(b));
    if (a != b) {
      return ::testing::AssertionFailure()
             << what << "[" << i << "] = " << actual[i] << ", expected " << expected[i];
    }
  }
  return ::testing::AssertionSuccess();
}

}  // namespace

::testing::AssertionResult SameRefinedValues(const v1::RefinedFrame& actual,
                                             const v1::RefinedFrame& expected) {
  if (actual.sequence() != expected.sequence() ||
      actual.capture_time_us() != expected.capture_time_us()) {
    return ::testing::AssertionFailure()
           << "frame " << actual.sequence() << " at " << actual.capture_time_us()
           << " us, expected frame " << expected.sequence() << " at " << expected.capture_time_us()
           << " us";
  }
  for (auto [what, a, b] :
       {std::tuple{"positions_m", &actual.positions_m(), &expected.positions_m()},
        std::tuple{"position_sigma_m", &actual.position_sigma_m(), &expected.position_sigma_m()},
        std::tuple{"bone_lengths_m", &actual.bone_lengths_m(), &expected.bone_lengths_m()},
        std::tuple{"angles_deg", &actual.angles_deg(), &expected.angles_deg()}}) {
    ::testing::AssertionResult same = SameFloats(what, *a, *b);
    if (!same) return same << " (frame " << actual.sequence() << ")";
  }
  if (actual.report().SerializeAsString() != expected.report().SerializeAsString()) {
    return ::testing::AssertionFailure()
           << "frame " << actual.sequence() << ": report " << actual.report().ShortDebugString()
           << ", expected " << expected.report().ShortDebugString();
  }
  return ::testing::AssertionSuccess();
}

std::vector<v1::RefinedFrame> Results(const std::vector<v1::RefineResponse>& responses) {
  std::vector<v1::RefinedFrame> results;
  for (const v1::RefineResponse& response : responses) {
    if (response.has_result()) results.push_back(response.result());
  }
  return results;
}

::testing::AssertionResult MatchesReference(const std::vector<v1::RefineResponse>& responses,
                                            const v1::SessionOpen& open,
                                            const std::vector<v1::Frame>& frames) {
  const std::vector<v1::RefinedFrame> expected = ReferenceResults(open, frames, {});
  const std::vector<v1::RefinedFrame> actual = Results(responses);
  if (actual.size() != expected.size()) {
    return ::testing::AssertionFailure()
           << actual.size() << " results, the reference has " << expected.size();
  }
  for (size_t k = 0; k < actual.size(); ++k) {
    if (::testing::AssertionResult same = SameRefinedValues(actual[k], expected[k]); !same) {
      return same << " (result " << k + 1 << ")";
    }
  }
  if (responses.empty() || !responses.back().has_summary()) {
    return ::testing::AssertionFailure() << "the last response is not the summary";
  }
  if (responses.back().summary().frames_refined() != frames.size()) {
    return ::testing::AssertionFailure()
           << "the summary counts " << responses.back().summary().frames_refined()
           << " frames refined, " << frames.size() << " were sent";
  }
  return ::testing::AssertionSuccess();
}

}  // namespace mocap::testing
