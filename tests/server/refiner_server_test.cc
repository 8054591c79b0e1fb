// The real server on 127.0.0.1:0 with the real stub: results equal the
// in-process Refiner bit for bit, every bad input gets its status or counter,
// concurrency, tokens, TLS, health, reflection, metrics and drain.
#include "server/refiner_server.h"

#include <atomic>
#include <chrono>
#include <fstream>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/barrier.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "core/motion/motion.h"
#include "core/pipeline/refiner.h"
#include "core/skeleton/builtin.h"
#include "core/synth/walk.h"
#include "gmock/gmock.h"
#include "grpcpp/client_context.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "gtest/gtest.h"
#include "mocap/refine/server/health.grpc.pb.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "proto/wire/session_config.h"
#include "server/checkpoint_state.h"
#include "tests/server/grpc_probe.h"
#include "tests/server/test_certificates.h"
#include "tests/server/test_server.h"

namespace mocap::testing {
namespace {

using ::testing::Contains;
using ::testing::HasSubstr;
using ::testing::Not;

// What a whole stream returned.
struct StreamRun {
  std::vector<v1::RefineResponse> responses;
  grpc::Status status;
};

// Writes the requests (then half-closes when close_writes) while a second
// thread reads, so flow control never stalls the test; 30 s deadline.
StreamRun RunStream(v1::Refiner::Stub& stub, const std::vector<v1::RefineRequest>& requests,
                    const std::string& token = "", bool close_writes = true) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  if (!token.empty()) context.AddMetadata("authorization", "Bearer " + token);
  auto stream = stub.Refine(&context);
  StreamRun run;
  std::thread reader([&] {
    v1::RefineResponse response;
    while (stream->Read(&response)) run.responses.push_back(response);
  });
  for (const v1::RefineRequest& request : requests) {
    if (!stream->Write(request)) break;
  }
  if (close_writes) stream->WritesDone();
  reader.join();
  run.status = stream->Finish();
  return run;
}

// A SessionOpen for a CLI method name; "_ref" methods get the true bone
// lengths of the synthetic walk (seed 1) as reference.
v1::SessionOpen OpenFor(const std::string& skeleton, const std::string& method_name,
                        uint32_t lag_ms = 0, uint64_t seed = 5) {
  absl::StatusOr<pipeline::MethodChoice> choice = pipeline::ParseMethodName(method_name);
  EXPECT_TRUE(choice.ok()) << choice.status();
  pipeline::Options options;
  options.method = choice->method;
  options.bone_lengths = choice->bone_lengths;
  options.seed = seed;
  options.lag_ms = static_cast<int>(lag_ms);
  if (choice->bone_lengths == pipeline::BoneLengthSource::kGiven) {
    synth::WalkOptions walk;
    walk.skeleton = skeleton;
    walk.duration_s = 0.1;
    absl::StatusOr<motion::Recording> clean = synth::Walk(walk);
    EXPECT_TRUE(clean.ok());
    const Eigen::VectorXd lengths =
        motion::BoneLengths(clean->skeleton, clean->frames.front().positions_m);
    options.reference_bone_lengths_m.assign(lengths.data(), lengths.data() + lengths.size());
  }
  return wire::SessionOpenToProto(skeleton, options);
}

void ExpectMatchesReference(const StreamRun& run, const v1::SessionOpen& open,
                            const std::vector<v1::Frame>& frames,
                            const wire::OpenDefaults& defaults) {
  ASSERT_TRUE(run.status.ok()) << run.status.error_code() << " " << run.status.error_message();
  ASSERT_FALSE(run.responses.empty());
  ASSERT_TRUE(run.responses.front().has_opened());
  const std::vector<v1::RefinedFrame> expected = ReferenceResults(open, frames, defaults);
  const std::vector<v1::RefinedFrame> actual = Results(run.responses);
  ASSERT_EQ(actual.size(), expected.size());
  for (size_t k = 0; k < actual.size(); ++k) {
    ASSERT_TRUE(SameRefinedValues(actual[k], expected[k]))
        << "method " << run.responses.front().opened().method_name();
  }
  ASSERT_TRUE(run.responses.back().has_summary());
  EXPECT_EQ(run.responses.back().summary().frames_refined(), expected.size());
}

std::unique_ptr<TestServer> StartServer(server::ServerOptions options = {}) {
  absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start(std::move(options));
  EXPECT_TRUE(server.ok()) << server.status();
  return server.ok() ? *std::move(server) : nullptr;
}

TEST(RefinerServer, ResultsEqualTheInProcessRefinerBitForBit) {
  std::unique_ptr<TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  auto stub = v1::Refiner::NewStub(server->Channel());
  struct Case {
    std::string skeleton;
    std::string method;
    uint32_t lag_ms;
  };
  for (const Case& c : std::vector<Case>{{"lower6", "raw", 0},
                                         {"lower6", "kf", 0},
                                         {"lower6", "tkf", 0},
                                         {"lower6", "tkf+de_raw", 0},
                                         {"lower6", "tkf_u-de_ref", 0},
                                         {"lower6", "tkf_g-de_tkf", 0},
                                         {"cmu21", "default", 0},
                                         {"cmu21", "kf", 100},
                                         {"lower6", "one_euro", 0},
                                         {"lower6", "kf+projection", 0}}) {
    SCOPED_TRACE(c.method + " on " + c.skeleton + " lag " + std::to_string(c.lag_ms));
    const v1::SessionOpen open = OpenFor(c.skeleton, c.method, c.lag_ms);
    const std::vector<v1::Frame> frames = WalkFrames(c.skeleton, 1.5, 30.0, /*seed=*/2);
    const StreamRun run = RunStream(*stub, SessionRequests(open, frames));
    ExpectMatchesReference(run, open, frames, {});
    ASSERT_FALSE(run.responses.empty());
    EXPECT_EQ(run.responses.front().opened().method_name(), c.method);
  }
}

TEST(RefinerServer, UnspecifiedMethodMeansTheServersDefault) {
  server::ServerOptions options;
  options.default_method = "tkf";
  std::unique_ptr<TestServer> server = StartServer(options);
  ASSERT_NE(server, nullptr);
  auto stub = v1::Refiner::NewStub(server->Channel());
  v1::SessionOpen open;
  open.set_skeleton("lower6");  // method, rate, seed, bone lengths unset
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 0.5, 30.0, 4);
  const StreamRun run = RunStream(*stub, SessionRequests(open, frames));
  ASSERT_TRUE(run.status.ok()) << run.status.error_message();
  const v1::SessionOpened& opened = run.responses.front().opened();
  EXPECT_EQ(opened.method(), v1::METHOD_TKF);
  EXPECT_EQ(opened.method_name(), "tkf");
  EXPECT_EQ(opened.seed(), 1u);               // seed 0 -> 1
  EXPECT_EQ(opened.nominal_rate_hz(), 30.0);  // rate 0 -> 30 Hz
  EXPECT_EQ(opened.position_unit(), "m");
  EXPECT_EQ(opened.skeleton().joint_names_size(), 6);
  wire::OpenDefaults defaults;
  defaults.method = *pipeline::ParseMethodName("tkf");
  ExpectMatchesReference(run, open, frames, defaults);
}

TEST(RefinerServer, PeriodicCheckpointsCarryTheLastSequence) {
  std::unique_ptr<TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  auto stub = v1::Refiner::NewStub(server->Channel());
  v1::SessionOpen open = OpenFor("lower6", "kf");
  open.set_checkpoint_interval_frames(10);
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 1.0, 30.0, 6);  // 30 frames
  const StreamRun run = RunStream(*stub, SessionRequests(open, frames));
  ASSERT_TRUE(run.status.ok());
  std::vector<uint64_t> checkpoints;
  uint64_t last_result = 0;
  for (const v1::RefineResponse& response : run.responses) {
    if (response.has_result()) last_result = response.result().sequence();
    if (!response.has_checkpoint()) continue;
    checkpoints.push_back(response.checkpoint().last_sequence());
    // A checkpoint follows the result of the frame it includes.
    EXPECT_EQ(response.checkpoint().last_sequence(), last_result);
    absl::StatusOr<server::CheckpointState> state =
        server::DecodeCheckpointState(response.checkpoint().state());
    ASSERT_TRUE(state.ok()) << state.status();
    EXPECT_EQ(state->skeleton, "lower6");
    EXPECT_EQ(state->method_name, "kf");
  }
  EXPECT_EQ(checkpoints, (std::vector<uint64_t>{10, 20, 30}));
  EXPECT_EQ(run.responses.back().summary().checkpoints_sent(), 3u);
}

TEST(RefinerServer, BadSessionsGetTheirStatusAndTheServerStaysUp) {
  std::unique_ptr<TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  auto stub = v1::Refiner::NewStub(server->Channel());
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 0.2, 30.0, 7);
  v1::SessionOpen good = OpenFor("lower6", "kf");

  struct Case {
    std::string name;
    std::vector<v1::RefineRequest> requests;
    grpc::StatusCode code;
    std::string message;
  };
  std::vector<Case> cases;
  {
    v1::SessionOpen open = good;
    open.set_skeleton("kinect_v9");
    cases.push_back({"unknown skeleton",
                     {OpenRequest(open)},
                     grpc::StatusCode::INVALID_ARGUMENT,
                     "SessionOpen.skeleton"});
  }
  {
    v1::SessionOpen open = good;
    open.set_method(static_cast<v1::Method>(99));
    cases.push_back({"unknown method",
                     {OpenRequest(open)},
                     grpc::StatusCode::INVALID_ARGUMENT,
                     "unknown method"});
  }
  {
    v1::SessionOpen open = OpenFor("lower6", "tkf+de_raw");
    open.set_bone_lengths(v1::BONE_LENGTHS_GIVEN);  // but no lengths
    cases.push_back({"given lengths missing",
                     {OpenRequest(open)},
                     grpc::StatusCode::INVALID_ARGUMENT,
                     "reference_bone_lengths_m"});
  }
  {
    v1::SessionOpen open = good;
    open.add_reference_bone_lengths_m(0.4f);  // lower6 has 5 bones
    cases.push_back(
        {"wrong bone count", {OpenRequest(open)}, grpc::StatusCode::INVALID_ARGUMENT, "5 bones"});
  }
  {
    v1::SessionOpen open = OpenFor("lower6", "raw");
    open.set_lag_ms(100);  // raw has no smoother
    cases.push_back(
        {"lag unsupported", {OpenRequest(open)}, grpc::StatusCode::INVALID_ARGUMENT, "lag"});
  }
  {
    v1::SessionOpen open = good;
    open.set_nominal_rate_hz(-30.0);
    cases.push_back({"negative rate",
                     {OpenRequest(open)},
                     grpc::StatusCode::INVALID_ARGUMENT,
                     "nominal_rate_hz"});
  }
  cases.push_back({"frame before open",
                   {FrameRequest(frames[0])},
                   grpc::StatusCode::FAILED_PRECONDITION,
                   "before SessionOpen"});
  cases.push_back({"second open",
                   {OpenRequest(good), OpenRequest(good)},
                   grpc::StatusCode::FAILED_PRECONDITION,
                   "already open"});
  cases.push_back({"empty request",
                   {OpenRequest(good), v1::RefineRequest()},
                   grpc::StatusCode::INVALID_ARGUMENT,
                   "neither open nor frame"});
  {
    v1::SessionOpen open = good;
    open.set_resume_checkpoint("garbage");
    cases.push_back({"corrupt checkpoint",
                     {OpenRequest(open)},
                     grpc::StatusCode::INVALID_ARGUMENT,
                     "resume_checkpoint"});
  }
  {
    v1::SessionOpen open = good;
    server::CheckpointState state;
    state.skeleton = "lower6";
    open.set_resume_checkpoint(server::EncodeCheckpointState(state));
    cases.push_back({"checkpoint without refiner state",
                     {OpenRequest(open)},
                     grpc::StatusCode::INVALID_ARGUMENT,
                     "resume_checkpoint"});
  }
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const StreamRun run = RunStream(*stub, c.requests);
    EXPECT_EQ(run.status.error_code(), c.code) << run.status.error_message();
    EXPECT_THAT(run.status.error_message(), HasSubstr(c.message));
  }
  // The server is still up and serves a good session.
  const StreamRun run = RunStream(*stub, SessionRequests(good, frames));
  ExpectMatchesReference(run, good, frames, {});
}

TEST(RefinerServer, AWrongPositionCountEndsTheSessionAfterTheValidResults) {
  std::unique_ptr<TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  auto stub = v1::Refiner::NewStub(server->Channel());
  const v1::SessionOpen open = OpenFor("lower6", "tkf");
  std::vector<v1::Frame> frames = WalkFrames("lower6", 0.2, 30.0, 8);  // 6 frames
  v1::Frame bad = frames[3];
  bad.mutable_positions_m()->Truncate(17);  // 3·6 = 18 expected
  std::vector<v1::RefineRequest> requests =
      SessionRequests(open, {frames[0], frames[1], frames[2]});
  requests.push_back(FrameRequest(bad));
  requests.push_back(FrameRequest(frames[4]));
  const StreamRun run = RunStream(*stub, requests);
  EXPECT_EQ(run.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(run.status.error_message(), HasSubstr("frame 4"));
  EXPECT_THAT(run.status.error_message(), HasSubstr("17 values"));
  // Frames 1..3 were valid: their results arrived before the error.
  const std::vector<v1::RefinedFrame> expected =
      ReferenceResults(open, {frames[0], frames[1], frames[2]}, {});
  const std::vector<v1::RefinedFrame> actual = Results(run.responses);
  ASSERT_EQ(actual.size(), 3u);
  for (size_t k = 0; k < 3; ++k) EXPECT_TRUE(SameRefinedValues(actual[k], expected[k]));
}

TEST(RefinerServer, BadValuesAreMissingJointsCountedWhileTheSessionGoesOn) {
  std::unique_ptr<TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  auto stub = v1::Refiner::NewStub(server->Channel());
  const v1::SessionOpen open = OpenFor("lower6", "tkf");
  std::vector<v1::Frame> frames = WalkFrames("lower6", 0.4, 30.0, 9);  // 12 frames
  // Frame 3: joint 0 NaN; frame 4: joint 1 +Inf; frame 5: joint 2 at 1 km;
  // frame 6: joint 3 confidence 0; frame 7: joint 4 confidence 1.5.
  frames[2].set_positions_m(0, std::numeric_limits<float>::quiet_NaN());
  frames[3].set_positions_m(4, std::numeric_limits<float>::infinity());
  frames[4].set_positions_m(7, 1000.0f);
  for (int k : {5, 6}) {
    for (int j = 0; j < 6; ++j) frames[k].add_confidence(1.0f);
  }
  frames[5].set_confidence(3, 0.0f);
  frames[6].set_confidence(4, 1.5f);
  std::vector<v1::RefineRequest> requests = SessionRequests(open, frames);
  // A duplicate of frame 8 and an older frame 2 after frame 8: both ignored.
  requests.insert(requests.begin() + 9, FrameRequest(frames[7]));
  requests.insert(requests.begin() + 10, FrameRequest(frames[1]));
  const StreamRun run = RunStream(*stub, requests);
  ExpectMatchesReference(run, open, frames, {});
  const std::vector<v1::RefinedFrame> results = Results(run.responses);
  ASSERT_EQ(results.size(), 12u);
  EXPECT_EQ(results[2].input().nonfinite_joints(), 1u);
  EXPECT_EQ(results[3].input().nonfinite_joints(), 1u);
  EXPECT_EQ(results[4].input().absurd_joints(), 1u);
  EXPECT_EQ(results[5].input().zero_confidence_joints(), 1u);
  EXPECT_EQ(results[6].input().confidence_out_of_range(), 1u);
  EXPECT_EQ(results[0].input().SerializeAsString(), "");  // a clean frame: nothing to report
  const v1::SessionSummary& summary = run.responses.back().summary();
  EXPECT_EQ(summary.frames_received(), 14u);
  EXPECT_EQ(summary.frames_refined(), 12u);
  EXPECT_EQ(summary.duplicates_ignored(), 2u);
  EXPECT_EQ(summary.frames_with_input_problems(), 5u);
  EXPECT_EQ(summary.missing_joint_frames(), 4u);  // NaN, Inf, 1 km, confidence 0 (1.5 -> 1)
}

TEST(RefinerServer, BeyondMaxSessionsIsResourceExhausted) {
  server::ServerOptions options;
  options.max_sessions = 2;
  std::unique_ptr<TestServer> server = StartServer(options);
  ASSERT_NE(server, nullptr);
  auto channel = server->Channel();
  auto stub = v1::Refiner::NewStub(channel);
  // Two open sessions, held open.
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::unique_ptr<grpc::ClientReaderWriter<v1::RefineRequest, v1::RefineResponse>>>
      streams;
  for (int i = 0; i < 2; ++i) {
    contexts.push_back(std::make_unique<grpc::ClientContext>());
    streams.push_back(stub->Refine(contexts.back().get()));
    ASSERT_TRUE(streams.back()->Write(OpenRequest(OpenFor("lower6", "kf"))));
    v1::RefineResponse opened;
    ASSERT_TRUE(streams.back()->Read(&opened));
    ASSERT_TRUE(opened.has_opened());
  }
  const StreamRun third = RunStream(*stub, {OpenRequest(OpenFor("lower6", "kf"))});
  EXPECT_EQ(third.status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(third.status.error_message(), HasSubstr("maximum of 2"));
  // Closing one frees its slot.
  streams[0]->WritesDone();
  v1::RefineResponse response;
  while (streams[0]->Read(&response)) {
  }
  EXPECT_TRUE(streams[0]->Finish().ok());
  const absl::Time deadline = absl::Now() + absl::Seconds(10);
  while (server->server().active_sessions() > 1 && absl::Now() < deadline) {
    absl::SleepFor(absl::Milliseconds(2));
  }
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 0.2, 30.0, 10);
  const v1::SessionOpen open = OpenFor("lower6", "kf");
  ExpectMatchesReference(RunStream(*stub, SessionRequests(open, frames)), open, frames, {});
  contexts[1]->TryCancel();
  while (streams[1]->Read(&response)) {
  }
  EXPECT_EQ(streams[1]->Finish().error_code(), grpc::StatusCode::CANCELLED);
  EXPECT_THAT(server->server().metrics().Scrape(),
              HasSubstr("mocap_rejections_total{reason=\"max_sessions\"} 1"));
}

TEST(RefinerServer, AnOversizeMessageIsResourceExhausted) {
  server::ServerOptions options;
  // 64 KiB: lower6's checkpoints (about 17 KB) still fit, so the session opens.
  options.max_message_bytes = 64 << 10;
  std::unique_ptr<TestServer> server = StartServer(options);
  ASSERT_NE(server, nullptr);
  auto stub = v1::Refiner::NewStub(server->Channel());
  v1::Frame huge;
  huge.set_sequence(1);
  for (int i = 0; i < 20000; ++i) huge.add_positions_m(0.0f);  // 80 kB of floats
  const StreamRun run =
      RunStream(*stub, {OpenRequest(OpenFor("lower6", "kf")), FrameRequest(huge)});
  EXPECT_EQ(run.status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
}

TEST(RefinerServer, SixtyFourConcurrentSessionsEachGetTheirOwnResults) {
  std::unique_ptr<TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  auto channel = server->Channel();
  const std::vector<std::pair<std::string, std::string>> kinds = {
      {"lower6", "kf"}, {"cmu21", "tkf"},           {"lower6", "tkf+de_raw"},
      {"cmu21", "raw"}, {"lower6", "default"},      {"lower6", "one_euro"},
      {"cmu21", "ukf"}, {"lower6", "kf+projection"}};
  constexpr int kSessions = 64;
  absl::Barrier* all_open = new absl::Barrier(kSessions);
  std::vector<StreamRun> runs(kSessions);
  std::vector<v1::SessionOpen> opens(kSessions);
  std::vector<std::vector<v1::Frame>> inputs(kSessions);
  for (int i = 0; i < kSessions; ++i) {
    const auto& [skeleton, method] = kinds[i % kinds.size()];
    opens[i] = OpenFor(skeleton, method, 0, /*seed=*/100 + i);
    inputs[i] = WalkFrames(skeleton, 0.5, 30.0, /*seed=*/i + 1);
  }
  std::vector<std::thread> clients;
  for (int i = 0; i < kSessions; ++i) {
    clients.emplace_back([&, i] {
      auto stub = v1::Refiner::NewStub(channel);
      grpc::ClientContext context;
      context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
      auto stream = stub->Refine(&context);
      StreamRun& run = runs[i];
      v1::RefineResponse response;
      bool opened = stream->Write(OpenRequest(opens[i])) && stream->Read(&response);
      if (opened) run.responses.push_back(response);
      // Every session is open before any sends a frame: they overlap for sure.
      if (all_open->Block()) delete all_open;
      if (opened) {
        std::thread reader([&] {
          v1::RefineResponse r;
          while (stream->Read(&r)) run.responses.push_back(r);
        });
        for (const v1::Frame& frame : inputs[i]) {
          if (!stream->Write(FrameRequest(frame))) break;
        }
        stream->WritesDone();
        reader.join();
      }
      run.status = stream->Finish();
    });
  }
  for (std::thread& client : clients) client.join();
  for (int i = 0; i < kSessions; ++i) {
    SCOPED_TRACE(absl::StrCat("session ", i));
    ExpectMatchesReference(runs[i], opens[i], inputs[i], {});
  }
  // Session ids are distinct.
  std::set<std::string> ids;
  for (const StreamRun& run : runs) ids.insert(run.responses.front().opened().session_id());
  EXPECT_EQ(ids.size(), static_cast<size_t>(kSessions));
}

TEST(RefinerServer, TokensAreRequiredAndNeverLogged) {
  const std::string tokens = ::testing::TempDir() + "/server_tokens.txt";
  std::ofstream(tokens) << "# stations\nstation-7-secret\n";
  server::ServerOptions options;
  options.auth_tokens_file = tokens;
  std::unique_ptr<TestServer> server = StartServer(options);
  ASSERT_NE(server, nullptr);
  auto channel = server->Channel();
  auto stub = v1::Refiner::NewStub(channel);
  const std::vector<v1::RefineRequest> requests = {OpenRequest(OpenFor("lower6", "kf"))};
  EXPECT_EQ(RunStream(*stub, requests).status.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(RunStream(*stub, requests, "guess").status.error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(RunStream(*stub, requests, "station-7-secret").status.ok());
  {
    grpc::ClientContext context;
    v1::DescribeSkeletonsResponse response;
    EXPECT_EQ(stub->DescribeSkeletons(&context, {}, &response).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
  }
  // Health stays reachable for probes without a token.
  EXPECT_EQ(HealthCheck(channel, "").value_or(-1), kServing);
  for (const std::string& line : server->log_lines()) {
    EXPECT_THAT(line, Not(HasSubstr("station-7-secret")));
    EXPECT_THAT(line, Not(HasSubstr("guess")));
  }
  EXPECT_THAT(server->server().metrics().Scrape(),
              HasSubstr("mocap_rejections_total{reason=\"unauthenticated\"} 3"));
}

TEST(RefinerServer, TlsAndMutualTlsWithCertificatesMadeByOpenssl) {
  absl::StatusOr<TestCertificates> certs =
      MakeTestCertificates(::testing::TempDir() + "/server_tls");
  ASSERT_TRUE(certs.ok()) << certs.status();
  auto read = [](const std::string& path) {
    std::ifstream file(path);
    return std::string(std::istreambuf_iterator<char>(file), {});
  };
  auto channel = [&](int port, bool with_client_cert, const std::string& ca) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = read(ca);
    if (with_client_cert) {
      ssl.pem_cert_chain = read(certs->client_cert);
      ssl.pem_private_key = read(certs->client_key);
    }
    grpc::ChannelArguments arguments;
    arguments.SetSslTargetNameOverride("localhost");
    return grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", port), grpc::SslCredentials(ssl),
                                     arguments);
  };
  auto describe = [](const std::shared_ptr<grpc::Channel>& ch) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    v1::DescribeSkeletonsResponse response;
    return v1::Refiner::NewStub(ch)->DescribeSkeletons(&context, {}, &response).error_code();
  };
  {
    server::ServerOptions options;
    options.tls_cert_file = certs->server_cert;
    options.tls_key_file = certs->server_key;
    std::unique_ptr<TestServer> server = StartServer(options);
    ASSERT_NE(server, nullptr);
    const int port = server->server().port();
    EXPECT_EQ(describe(channel(port, false, certs->ca_cert)), grpc::StatusCode::OK);
    EXPECT_EQ(describe(server->Channel()), grpc::StatusCode::UNAVAILABLE);  // plaintext
    EXPECT_EQ(describe(channel(port, false, certs->other_ca_cert)),
              grpc::StatusCode::UNAVAILABLE);  // the server's certificate is not trusted
  }
  {
    // A plaintext health port beside the TLS port: probes get health there,
    // Refiner calls are refused.
    server::ServerOptions options;
    options.tls_cert_file = certs->server_cert;
    options.tls_key_file = certs->server_key;
    options.health_listen_address = "127.0.0.1:0";
    std::unique_ptr<TestServer> server = StartServer(options);
    ASSERT_NE(server, nullptr);
    ASSERT_GT(server->server().health_port(), 0);
    auto plaintext = grpc::CreateChannel(absl::StrCat("127.0.0.1:", server->server().health_port()),
                                         grpc::InsecureChannelCredentials());
    EXPECT_EQ(HealthCheck(plaintext, "").value_or(-1), kServing);
    EXPECT_EQ(describe(plaintext), grpc::StatusCode::UNAUTHENTICATED);
    EXPECT_EQ(describe(channel(server->server().port(), false, certs->ca_cert)),
              grpc::StatusCode::OK);
  }
  {
    server::ServerOptions options;
    options.tls_cert_file = certs->server_cert;
    options.tls_key_file = certs->server_key;
    options.tls_client_ca_file = certs->ca_cert;
    std::unique_ptr<TestServer> server = StartServer(options);
    ASSERT_NE(server, nullptr);
    const int port = server->server().port();
    EXPECT_EQ(describe(channel(port, true, certs->ca_cert)), grpc::StatusCode::OK);
    EXPECT_EQ(describe(channel(port, false, certs->ca_cert)),
              grpc::StatusCode::UNAVAILABLE);  // no client certificate
  }
}

// Watch, on either API: the name's status at once, then its change when
// the drain starts; an unknown name is SERVICE_UNKNOWN.
TEST(RefinerServer, HealthWatchFollowsTheDrain) {
  std::unique_ptr<TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  auto stub = grpc::health::v1::Health::NewStub(server->Channel());
  using grpc::health::v1::HealthCheckResponse;
  auto watch = [&stub](const std::string& name, grpc::ClientContext* context) {
    context->set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(20)));
    grpc::health::v1::HealthCheckRequest request;
    request.set_service(name);
    return stub->Watch(context, request);
  };
  grpc::ClientContext unknown_context;
  auto unknown = watch("no.such.Service", &unknown_context);
  HealthCheckResponse response;
  ASSERT_TRUE(unknown->Read(&response));
  EXPECT_EQ(response.status(), HealthCheckResponse::SERVICE_UNKNOWN);
  unknown_context.TryCancel();

  grpc::ClientContext context;
  auto refiner = watch("mocap.refine.v1.Refiner", &context);
  ASSERT_TRUE(refiner->Read(&response));
  EXPECT_EQ(response.status(), HealthCheckResponse::SERVING);
  server->server().StartDrain();
  ASSERT_TRUE(refiner->Read(&response));
  EXPECT_EQ(response.status(), HealthCheckResponse::NOT_SERVING);
  context.TryCancel();
}

TEST(RefinerServer, HealthReflectionAndMetricsAnswer) {
  server::ServerOptions options;
  options.metrics_address = "127.0.0.1:0";
  std::unique_ptr<TestServer> server = StartServer(options);
  ASSERT_NE(server, nullptr);
  auto channel = server->Channel();
  EXPECT_EQ(HealthCheck(channel, "").value_or(-1), kServing);
  EXPECT_EQ(HealthCheck(channel, "mocap.refine.v1.Refiner").value_or(-1), kServing);
  EXPECT_EQ(HealthCheck(channel, "no.such.Service").status().code(), absl::StatusCode::kNotFound);

  absl::StatusOr<std::vector<std::string>> services = ListServices(channel);
  ASSERT_TRUE(services.ok()) << services.status();
  EXPECT_THAT(*services, Contains("mocap.refine.v1.Refiner"));
  EXPECT_THAT(*services, Contains("grpc.health.v1.Health"));
  EXPECT_THAT(*services, Contains("grpc.reflection.v1alpha.ServerReflection"));

  auto stub = v1::Refiner::NewStub(channel);
  const v1::SessionOpen open = OpenFor("lower6", "kf");
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 0.3, 30.0, 11);  // 9 frames
  ASSERT_TRUE(RunStream(*stub, SessionRequests(open, frames)).status.ok());
  ASSERT_GT(server->server().metrics_port(), 0);
  // The client has the stream's status before the server's reactor has
  // finished the session (its OnDone counts it): scrape until the closed
  // session is counted, for at most 5 s.
  absl::StatusOr<std::string> page;
  for (int attempt = 0; attempt < 250; ++attempt) {
    page = HttpGet(server->server().metrics_port(), "/metrics");
    ASSERT_TRUE(page.ok()) << page.status();
    if (absl::StrContains(*page, "mocap_active_sessions 0")) break;
    absl::SleepFor(absl::Milliseconds(20));
  }
  EXPECT_THAT(*page, HasSubstr("200 OK"));
  EXPECT_THAT(*page, HasSubstr("mocap_frames_total{result=\"refined\"} 9"));
  EXPECT_THAT(*page, HasSubstr("mocap_sessions_total{outcome=\"ok\"} 1"));
  EXPECT_THAT(*page, HasSubstr("mocap_active_sessions 0"));
  EXPECT_THAT(*page, HasSubstr("mocap_frame_processing_seconds_count 9"));
}

TEST(RefinerServer, DescribeSkeletonsListsTheBuiltIns) {
  std::unique_ptr<TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  auto stub = v1::Refiner::NewStub(server->Channel());
  grpc::ClientContext context;
  v1::DescribeSkeletonsResponse response;
  ASSERT_TRUE(stub->DescribeSkeletons(&context, {}, &response).ok());
  ASSERT_EQ(response.skeletons_size(), static_cast<int>(skeleton::BuiltInNames().size()));
  for (int i = 0; i < response.skeletons_size(); ++i) {
    const skeleton::Skeleton expected = *skeleton::BuiltIn(skeleton::BuiltInNames()[i]);
    const v1::SkeletonDescription& described = response.skeletons(i);
    EXPECT_EQ(described.name(), expected.name());
    EXPECT_EQ(described.joint_names_size(), expected.joint_count());
    EXPECT_EQ(described.bones_size(), expected.bone_count());
    EXPECT_EQ(described.angle_names_size(), static_cast<int>(expected.angles().size()));
  }
  EXPECT_THAT(response.method_names(), Contains("tkf+de_raw"));
  grpc::ClientContext unknown_context;
  v1::DescribeSkeletonsRequest unknown;
  unknown.set_name("kinect_v9");
  EXPECT_EQ(stub->DescribeSkeletons(&unknown_context, unknown, &response).error_code(),
            grpc::StatusCode::NOT_FOUND);
}

TEST(RefinerServer, DrainSendsFinalCheckpointsThenUnavailable) {
  server::ServerOptions options;
  options.drain_timeout_s = 20.0;
  std::unique_ptr<TestServer> server = StartServer(options);
  ASSERT_NE(server, nullptr);
  auto channel = server->Channel();
  auto stub = v1::Refiner::NewStub(channel);
  constexpr int kStreams = 3;
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::unique_ptr<grpc::ClientReaderWriter<v1::RefineRequest, v1::RefineResponse>>>
      streams;
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 0.2, 30.0, 12);  // 6 frames
  for (int i = 0; i < kStreams; ++i) {
    contexts.push_back(std::make_unique<grpc::ClientContext>());
    contexts.back()->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    streams.push_back(stub->Refine(contexts.back().get()));
    ASSERT_TRUE(streams.back()->Write(OpenRequest(OpenFor("lower6", "tkf"))));
    v1::RefineResponse response;
    ASSERT_TRUE(streams.back()->Read(&response));
    // Stream i sends i + 4 frames and waits for their results.
    for (int k = 0; k < i + 4; ++k) {
      ASSERT_TRUE(streams.back()->Write(FrameRequest(frames[k])));
      ASSERT_TRUE(streams.back()->Read(&response));
      ASSERT_TRUE(response.has_result());
    }
  }
  server->server().StartDrain();
  EXPECT_EQ(HealthCheck(channel, "").value_or(-1), kNotServing);
  EXPECT_EQ(HealthCheck(channel, "mocap.refine.v1.Refiner").value_or(-1), kNotServing);
  for (int i = 0; i < kStreams; ++i) {
    SCOPED_TRACE(absl::StrCat("stream ", i));
    std::vector<v1::RefineResponse> rest;
    v1::RefineResponse response;
    while (streams[i]->Read(&response)) rest.push_back(response);
    const grpc::Status status = streams[i]->Finish();
    ASSERT_EQ(rest.size(), 1u);
    ASSERT_TRUE(rest[0].has_checkpoint());
    EXPECT_EQ(rest[0].checkpoint().last_sequence(), frames[i + 3].sequence());
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE);
    EXPECT_THAT(status.error_message(), HasSubstr("draining"));
  }
  // While draining, new streams are refused.
  EXPECT_EQ(RunStream(*stub, {OpenRequest(OpenFor("lower6", "kf"))}).status.error_code(),
            grpc::StatusCode::UNAVAILABLE);
  server->server().Drain();
  EXPECT_EQ(server->server().active_sessions(), 0);
}

}  // namespace
}  // namespace mocap::testing
