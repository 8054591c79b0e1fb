// Test support for the service: the real RefinerServer on 127.0.0.1:0 with
// its logs captured, seeded input frames from the synthetic walk, the
// in-process reference a gRPC result must equal bit for bit, and the request
// builders that need the wire conversions or a stub (the plain message
// builders are in requests.h, included here).
//
//   absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start({});
//   auto stub = mocap::refine::v1::Refiner::NewStub((*server)->Channel());
//   std::vector<v1::Frame> frames = WalkFrames("lower6", 2.0, 30.0, /*seed=*/3);
//   std::vector<v1::RefinedFrame> expected = ReferenceResults(open, frames, {});
#ifndef MOCAP_TESTS_SERVER_TEST_SERVER_H_
#define MOCAP_TESTS_SERVER_TEST_SERVER_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/pipeline/method_spec.h"
#include "grpcpp/channel.h"
#include "grpcpp/support/status.h"
#include "gtest/gtest.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "proto/wire/session_config.h"
#include "server/json_logger.h"
#include "server/refiner_server.h"
#include "tests/server/requests.h"

namespace mocap::testing {

namespace v1 = ::mocap::refine::v1;

// The completion-queue threads the tests' servers get in place of the
// server's default: the environment's MOCAP_TEST_COMPLETION_QUEUE_THREADS (a
// number >= 0; 0 = gRPC's callback API), or nullopt when it is not set.
// tests/server/CMakeLists.txt registers the service suites a second time with
// it 0, so both APIs pass the same tests. With it set, ::testing::TempDir()
// is a folder of its own (<TEST_TMPDIR or /tmp>/mocap-completion-queue-<N>/,
// set before main), so a test and its copy may run at the same time without
// sharing files.
std::optional<int> TestCompletionQueueThreads();

class TestServer final {
 public:
  TestServer(const TestServer&) = delete;
  TestServer& operator=(const TestServer&) = delete;
  ~TestServer();

  // options.listen_address is replaced by 127.0.0.1:0, and
  // completion_queue_threads by TestCompletionQueueThreads() when that is set.
  static absl::StatusOr<std::unique_ptr<TestServer>> Start(server::ServerOptions options);

  server::RefinerServer& server() { return *server_; }
  std::string address() const;
  // A plaintext channel to the server.
  std::shared_ptr<grpc::Channel> Channel() const;
  std::vector<std::string> log_lines();

 private:
  TestServer();
  absl::Mutex mutex_;
  std::vector<std::string> lines_ ABSL_GUARDED_BY(mutex_);
  server::JsonLogger logger_;
  std::unique_ptr<server::RefinerServer> server_;
};

// A failover in the middle of a run: once `sessions` sessions are open on the
// server (waiting up to 20 s; a test failure if they are not), lets frames
// flow for 300 ms, then drains it (final checkpoints, UNAVAILABLE, stop).
void DrainOnceOpen(TestServer& server, int sessions);

// An open of a method by its CLI name ("kf", "tkf", "default_ref", ...):
// wire::SessionOpenToProto of pipeline::Options with that method, bone-length
// source and lag, every other option its default.
v1::RefineRequest OpenRequest(const std::string& skeleton, const std::string& method_name,
                              int lag_ms = 0, uint32_t checkpoint_interval_frames = 0);

// An open with only these fields set; the rest stay unset, so the server
// fills them from its own defaults (what a hostile or minimal client sends).
v1::RefineRequest BareOpenRequest(const std::string& skeleton, double rate_hz, uint32_t lag_ms,
                                  pipeline::Method method = pipeline::Method::kDefault,
                                  uint32_t checkpoint_interval_frames = 0);

// Sends one open, half-closes at once and drains the stream; how it ended
// (OK = the session opened).
grpc::Status OpenOnce(v1::Refiner::Stub& stub, const v1::RefineRequest& open,
                      std::chrono::system_clock::time_point deadline);

// Frames of a seeded synthetic walk as a station sends them, sequences 1..K,
// with mild seeded noise so the filters have work to do.
std::vector<v1::Frame> WalkFrames(const std::string& skeleton, double duration_s, double rate_hz,
                                  uint64_t seed);

// What the in-process pipeline::Refiner returns for these frames (flushed at
// the end), through the same wire conversions the server uses.
std::vector<v1::RefinedFrame> ReferenceResults(const v1::SessionOpen& open,
                                               const std::vector<v1::Frame>& frames,
                                               const wire::OpenDefaults& defaults);

// Same sequence, capture time, report and bit-identical float values
// (positions, sigmas, bone lengths, angles; NaN = NaN of the same bits).
// Timing and input problems are not compared.
::testing::AssertionResult SameRefinedValues(const v1::RefinedFrame& actual,
                                             const v1::RefinedFrame& expected);

// The results of a Refine stream's responses, in order.
std::vector<v1::RefinedFrame> Results(const std::vector<v1::RefineResponse>& responses);

// A whole stream's responses against the in-process reference: every result
// SameRefinedValues as ReferenceResults(open, frames, {}), in order, and a
// last response that is the summary of all the frames.
::testing::AssertionResult MatchesReference(const std::vector<v1::RefineResponse>& responses,
                                            const v1::SessionOpen& open,
                                            const std::vector<v1::Frame>& frames);

}  // namespace mocap::testing

#endif  // MOCAP_TESTS_SERVER_TEST_SERVER_H_
