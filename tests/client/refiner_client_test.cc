// mocap_client against the real server on 127.0.0.1:0.
#include "client/lib/refiner_client.h"

#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "core/pipeline/refiner.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/wire/frame_conversion.h"
#include "proto/wire/session_config.h"
#include "tests/server/test_certificates.h"
#include "tests/server/test_server.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::client {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

std::unique_ptr<testing::TestServer> StartServer(server::ServerOptions options = {}) {
  absl::StatusOr<std::unique_ptr<testing::TestServer>> server =
      testing::TestServer::Start(std::move(options));
  EXPECT_TRUE(server.ok()) << server.status();
  return server.ok() ? *std::move(server) : nullptr;
}

ConnectionOptions To(const testing::TestServer& server) {
  ConnectionOptions options;
  options.server = server.address();
  options.connect_timeout_s = 5.0;
  return options;
}

SessionOptions Tkf(const std::string& skeleton) {
  SessionOptions options;
  options.skeleton = skeleton;
  options.refiner.method = pipeline::Method::kTobit;
  options.refiner.seed = 3;
  return options;
}

// The frames of WalkFrames as core frames (what a station has).
std::vector<motion::Frame> CoreFrames(const std::vector<v1::Frame>& frames, int joint_count) {
  std::vector<motion::Frame> out;
  for (const v1::Frame& frame : frames) {
    out.push_back(wire::FrameFromProto(frame, joint_count, {})->frame);
  }
  return out;
}

TEST(RefinerClient, StreamsFramesAndDeliversEachResultToTheCallbackInOrder) {
  std::unique_ptr<testing::TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  absl::StatusOr<std::unique_ptr<RefinerClient>> client = RefinerClient::Connect(To(*server));
  ASSERT_THAT(client.status(), IsOk());
  absl::Mutex mutex;
  std::vector<v1::RefineResponse> responses;
  const SessionOptions options = Tkf("lower6");
  absl::StatusOr<std::unique_ptr<ClientSession>> session =
      (*client)->Open(options, [&](const v1::RefineResponse& response) {
        absl::MutexLock lock(&mutex);
        responses.push_back(response);
      });
  ASSERT_THAT(session.status(), IsOk());
  EXPECT_EQ((*session)->opened().skeleton().name(), "lower6");
  EXPECT_EQ((*session)->opened().method_name(), "tkf");
  const std::vector<v1::Frame> frames = testing::WalkFrames("lower6", 1.0, 30.0, 5);
  const std::vector<motion::Frame> core = CoreFrames(frames, 6);
  for (size_t k = 0; k < core.size(); ++k) {
    ASSERT_THAT((*session)->Send(k + 1, core[k]), IsOk());
  }
  ASSERT_THAT((*session)->Close(), IsOk());
  EXPECT_THAT((*session)->Close(), IsOk());  // idempotent
  // The results equal the in-process Refiner's for the same options.
  const std::vector<v1::RefinedFrame> expected = testing::ReferenceResults(
      wire::SessionOpenToProto(options.skeleton, options.refiner), frames, {});
  absl::MutexLock lock(&mutex);
  const std::vector<v1::RefinedFrame> actual = testing::Results(responses);
  ASSERT_EQ(actual.size(), expected.size());
  for (size_t k = 0; k < actual.size(); ++k) {
    EXPECT_TRUE(testing::SameRefinedValues(actual[k], expected[k]));
  }
  ASSERT_TRUE(responses.back().has_summary());
  EXPECT_EQ(responses.back().summary().frames_refined(), frames.size());
}

TEST(RefinerClient, QueueModeHandsOutResponsesUntilTheEnd) {
  std::unique_ptr<testing::TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  auto client = RefinerClient::Connect(To(*server));
  ASSERT_THAT(client.status(), IsOk());
  auto session = (*client)->Open(Tkf("cmu21"));
  ASSERT_THAT(session.status(), IsOk());
  const std::vector<v1::Frame> frames = testing::WalkFrames("cmu21", 0.2, 30.0, 6);
  for (const v1::Frame& frame : frames) ASSERT_THAT((*session)->Send(frame), IsOk());
  // A result per frame is already on its way; take the first before closing.
  std::optional<v1::RefineResponse> first = (*session)->Next();
  ASSERT_TRUE(first.has_value());
  ASSERT_TRUE(first->has_result());
  EXPECT_EQ(first->result().sequence(), 1u);
  ASSERT_THAT((*session)->Close(), IsOk());
  int results = 1;
  bool summary = false;
  while (std::optional<v1::RefineResponse> response = (*session)->Next()) {
    results += response->has_result() ? 1 : 0;
    summary = summary || response->has_summary();
  }
  EXPECT_EQ(results, static_cast<int>(frames.size()));
  EXPECT_TRUE(summary);
}

TEST(RefinerClient, RefusedOpensAndBadFramesComeBackAsClearErrors) {
  std::unique_ptr<testing::TestServer> server = StartServer();
  ASSERT_NE(server, nullptr);
  auto client = RefinerClient::Connect(To(*server));
  ASSERT_THAT(client.status(), IsOk());
  SessionOptions unknown = Tkf("kinect_v9");
  absl::StatusOr<std::unique_ptr<ClientSession>> refused = (*client)->Open(unknown);
  EXPECT_THAT(refused.status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("opening the session")));
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr(server->address()));
  EXPECT_THAT(std::string(refused.status().message()), HasSubstr("kinect_v9"));

  auto session = (*client)->Open(Tkf("lower6"));
  ASSERT_THAT(session.status(), IsOk());
  v1::Frame bad = testing::WalkFrames("lower6", 0.1, 30.0, 7)[0];
  bad.mutable_positions_m()->RemoveLast();
  ASSERT_THAT((*session)->Send(bad), IsOk());  // the error comes back asynchronously
  EXPECT_THAT((*session)->Close(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 1")));
  // After the end, Send says why the stream ended.
  EXPECT_THAT((*session)->Send(bad),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("has ended")));
}

TEST(RefinerClient, ConnectFailsClearlyWhenNoServerListens) {
  ConnectionOptions options;
  options.server = "127.0.0.1:1";  // a port nobody serves (privileged, unused)
  options.connect_timeout_s = 0.5;
  EXPECT_THAT(RefinerClient::Connect(options).status(),
              StatusIs(absl::StatusCode::kUnavailable, HasSubstr("127.0.0.1:1")));
  options.tls_cert_file = "client.pem";  // without a key, without a CA
  EXPECT_THAT(RefinerClient::Connect(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("tls_key")));
}

TEST(RefinerClient, SendsTheBearerToken) {
  const std::string tokens = ::testing::TempDir() + "/client_tokens.txt";
  std::ofstream(tokens) << "lab-token-1\n";
  server::ServerOptions server_options;
  server_options.auth_tokens_file = tokens;
  std::unique_ptr<testing::TestServer> server = StartServer(server_options);
  ASSERT_NE(server, nullptr);
  ConnectionOptions options = To(*server);
  auto anonymous = RefinerClient::Connect(options);
  ASSERT_THAT(anonymous.status(), IsOk());
  EXPECT_THAT((*anonymous)->Open(Tkf("lower6")).status(),
              StatusIs(absl::StatusCode::kUnauthenticated, HasSubstr("check the token")));
  EXPECT_THAT((*anonymous)->DescribeSkeletons().status(),
              StatusIs(absl::StatusCode::kUnauthenticated, ::testing::_));
  options.token = "lab-token-1";
  auto client = RefinerClient::Connect(options);
  ASSERT_THAT(client.status(), IsOk());
  auto session = (*client)->Open(Tkf("lower6"));
  ASSERT_THAT(session.status(), IsOk());
  EXPECT_THAT((*session)->Close(), IsOk());
  absl::StatusOr<v1::DescribeSkeletonsResponse> skeletons = (*client)->DescribeSkeletons("lower6");
  ASSERT_THAT(skeletons.status(), IsOk());
  ASSERT_EQ(skeletons->skeletons_size(), 1);
  EXPECT_EQ(skeletons->skeletons(0).joint_names_size(), 6);
}

TEST(RefinerClient, ConnectsOverTlsAndMutualTls) {
  absl::StatusOr<testing::TestCertificates> certs =
      testing::MakeTestCertificates(::testing::TempDir() + "/client_tls");
  ASSERT_THAT(certs.status(), IsOk());
  server::ServerOptions server_options;
  server_options.tls_cert_file = certs->server_cert;
  server_options.tls_key_file = certs->server_key;
  server_options.tls_client_ca_file = certs->ca_cert;
  std::unique_ptr<testing::TestServer> server = StartServer(server_options);
  ASSERT_NE(server, nullptr);
  ConnectionOptions options = To(*server);
  options.tls_ca_file = certs->ca_cert;
  options.tls_server_name = "localhost";
  options.connect_timeout_s = 2.0;
  // Without a client certificate the handshake fails.
  EXPECT_THAT(RefinerClient::Connect(options).status(),
              StatusIs(absl::StatusCode::kUnavailable, HasSubstr("TLS")));
  options.tls_cert_file = certs->client_cert;
  options.tls_key_file = certs->client_key;
  auto client = RefinerClient::Connect(options);
  ASSERT_THAT(client.status(), IsOk());
  auto session = (*client)->Open(Tkf("lower6"));
  ASSERT_THAT(session.status(), IsOk());
  for (const v1::Frame& frame : testing::WalkFrames("lower6", 0.2, 30.0, 8)) {
    ASSERT_THAT((*session)->Send(frame), IsOk());
  }
  EXPECT_THAT((*session)->Close(), IsOk());
  options.tls_ca_file = ::testing::TempDir() + "/client_tls/missing.pem";
  EXPECT_THAT(RefinerClient::Connect(options).status(),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("missing.pem")));
}

}  // namespace
}  // namespace mocap::client
