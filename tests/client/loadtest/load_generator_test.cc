// The load generator in process: a few stations for about a second against
// the real server on 127.0.0.1:0 (tests/server/test_server.h), the counts
// and the report's shape; the config's bounds; the replay's closed form;
// CPU per frame on a known pair of samples.
#include "client/loadtest/load_generator.h"

#include <unistd.h>

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "client/loadtest/process_sample.h"
#include "client/loadtest/replay.h"
#include "core/io/json_value.h"
#include "core/synth/walk.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/server/test_server.h"

namespace mocap::loadtest {
namespace {

using ::testing::ElementsAre;
using ::testing::Pair;

// 2 s of the lower6 walk at 30 Hz: 60 frames, replayed in a loop.
motion::Recording Walk() {
  synth::WalkOptions walk;
  walk.skeleton = "lower6";
  walk.duration_s = 2.0;
  walk.rate_hz = 30.0;
  walk.seed = 5;
  absl::StatusOr<motion::Recording> recording = synth::Walk(walk);
  EXPECT_TRUE(recording.ok()) << recording.status();
  return recording.ok() ? *std::move(recording) : motion::Recording{};
}

client::SessionOptions KalmanSessions() {
  client::SessionOptions options;
  options.skeleton = "lower6";
  const pipeline::MethodChoice choice = *pipeline::ParseMethodName("kf");
  options.refiner.method = choice.method;
  options.refiner.bone_lengths = choice.bone_lengths;
  options.refiner.nominal_rate_hz = 30.0;
  options.refiner.seed = 3;
  return options;
}

client::ConnectionOptions To(const testing::TestServer& server) {
  client::ConnectionOptions connection;
  connection.server = server.address();
  connection.connect_timeout_s = 10.0;
  return connection;
}

LoadConfig ShortRun(int sessions) {
  LoadConfig config;
  config.sessions = sessions;
  config.ramp_s = 0.2;
  config.duration_s = 1.0;
  config.progress = false;
  return config;
}

TEST(LoadtestGenerator, FewSessionsAreAdmittedAndEveryFrameSentIsAnswered) {
  absl::StatusOr<std::unique_ptr<testing::TestServer>> server = testing::TestServer::Start({});
  ASSERT_TRUE(server.ok()) << server.status();
  const motion::Recording recording = Walk();
  Servers servers(To(**server), {(*server)->address()}, kDefaultConnections);
  LoadConfig config = ShortRun(3);
  config.server_pid = getpid();  // the server runs in this process
  absl::StatusOr<LoadResult> result = RunLoad(servers, KalmanSessions(), recording, config);
  ASSERT_TRUE(result.ok()) << result.status();

  EXPECT_EQ(result->sessions, 3);
  EXPECT_EQ(result->admitted, 3);
  EXPECT_EQ(result->rejected, 0);
  EXPECT_THAT(result->status_codes, ElementsAre(Pair("OK", 3)));
  // Station i of 3 sends at 30 Hz from its open (after ramp_s · i/3) until
  // ramp_s + duration_s: more than 1 s each, so at least 3 · 31 frames.
  EXPECT_GE(result->sent, 3 * 31);
  EXPECT_EQ(result->received, result->sent);
  EXPECT_EQ(result->lost, 0);
  EXPECT_EQ(result->unexpected, 0);
  EXPECT_EQ(result->reconnects, 0);
  // One latency and one processing time per result, ascending, and positive:
  // a result arrives after its frame's intended send time.
  ASSERT_EQ(static_cast<int64_t>(result->latency_ms.size()), result->received);
  ASSERT_EQ(static_cast<int64_t>(result->processing_us.size()), result->received);
  EXPECT_TRUE(std::is_sorted(result->latency_ms.begin(), result->latency_ms.end()));
  EXPECT_GT(result->latency_ms.front(), 0.0);
  EXPECT_DOUBLE_EQ(result->offered_fps, 3 * 30.0);  // admitted · the recording's rate
  EXPECT_GT(result->throughput_fps, 0.0);
  ASSERT_TRUE(result->server_cpu_percent.has_value());
  ASSERT_TRUE(result->server_rss_mb.has_value());
  EXPECT_GT(*result->server_rss_mb, 0.0);
  EXPECT_TRUE(result->client_cpu_percent.has_value());  // this process, always sampled
  // With a pid and results in the window: CPU per frame, ≥ 0 (the window's
  // CPU time may round to 0 clock ticks in a run this short).
  ASSERT_TRUE(result->server_cpu_us_per_frame.has_value());
  EXPECT_GE(*result->server_cpu_us_per_frame, 0.0);
  EXPECT_TRUE(Sustainable(*result, /*p99_ms=*/1e9));
  EXPECT_FALSE(Sustainable(*result, /*p99_ms=*/0.0));  // latencies are > 0

  // The JSON report: every key `mocap-refine loadtest --json` writes, with
  // the counts above.
  io::JsonWriter json;
  json.BeginObject();
  ResultJson(json, *result);
  json.EndObject();
  absl::StatusOr<io::JsonValue> report = io::ParseJson(json.Take(), "report");
  ASSERT_TRUE(report.ok()) << report.status();
  std::vector<std::string> keys;
  for (const auto& [key, value] : report->members()) keys.push_back(key);
  EXPECT_THAT(keys, ElementsAre("sessions", "sessions_admitted", "sessions_rejected", "frames_sent",
                                "frames_received", "frames_lost", "frames_unexpected", "reconnects",
                                "latency_ms", "throughput_fps", "offered_fps",
                                "server_processing_us", "status_codes", "server_cpu_percent",
                                "server_rss_mb", "client_cpu_percent", "server_cpu_us_per_frame"));
  EXPECT_EQ(report->Find("sessions_admitted")->number(), 3.0);
  EXPECT_EQ(report->Find("frames_sent")->number(), static_cast<double>(result->sent));
  EXPECT_EQ(report->Find("frames_received")->number(), static_cast<double>(result->sent));
  EXPECT_EQ(report->Find("frames_lost")->number(), 0.0);
  EXPECT_EQ(report->Find("status_codes")->Find("OK")->number(), 3.0);
  std::vector<std::string> latency_keys;
  for (const auto& [key, value] : report->Find("latency_ms")->members()) {
    latency_keys.push_back(key);
    EXPECT_TRUE(value.is_number()) << key;
  }
  EXPECT_THAT(latency_keys, ElementsAre("p50", "p90", "p99", "p999", "max"));
  // Written with 6 significant digits (json_writer.h: %.6g).
  EXPECT_NEAR(report->Find("latency_ms")->Find("max")->number(), result->latency_ms.back(),
              1e-5 * result->latency_ms.back());
}

TEST(LoadtestGenerator, CountsTheSessionsTheServerRefuses) {
  server::ServerOptions options;
  options.max_sessions = 2;
  absl::StatusOr<std::unique_ptr<testing::TestServer>> server = testing::TestServer::Start(options);
  ASSERT_TRUE(server.ok()) << server.status();
  Servers servers(To(**server), {(*server)->address()}, kDefaultConnections);
  LoadConfig config = ShortRun(4);
  config.duration_s = 0.5;
  absl::StatusOr<LoadResult> result = RunLoad(servers, KalmanSessions(), Walk(), config);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->admitted, 2);
  EXPECT_EQ(result->rejected, 2);
  EXPECT_THAT(result->status_codes, ElementsAre(Pair("OK", 2), Pair("RESOURCE_EXHAUSTED", 2)));
  EXPECT_EQ(result->lost, 0);
  EXPECT_FALSE(result->server_cpu_percent.has_value());  // no server_pid
  EXPECT_FALSE(result->server_cpu_us_per_frame.has_value());
  EXPECT_FALSE(Sustainable(*result, 1e9));  // refusals
}

TEST(LoadtestGenerator, SessionsResumeOnTheNextServerWhenTheFirstDrainsAndLoseNothing) {
  absl::StatusOr<std::unique_ptr<testing::TestServer>> first = testing::TestServer::Start({});
  ASSERT_TRUE(first.ok()) << first.status();
  absl::StatusOr<std::unique_ptr<testing::TestServer>> second = testing::TestServer::Start({});
  ASSERT_TRUE(second.ok()) << second.status();
  Servers servers(To(**first), {(*first)->address(), (*second)->address()}, kDefaultConnections);
  client::SessionOptions options = KalmanSessions();
  options.checkpoint_interval_frames = 10;
  LoadConfig config = ShortRun(3);
  config.duration_s = 2.0;
  absl::StatusOr<LoadResult> result;
  std::thread run([&] { result = RunLoad(servers, options, Walk(), config); });
  testing::DrainOnceOpen(**first, 3);  // once the three sessions are open there
  run.join();
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->admitted, 3);
  EXPECT_THAT(result->status_codes, ElementsAre(Pair("OK", 3)));
  EXPECT_GE(result->reconnects, 3);  // each session resumed at least once
  EXPECT_EQ(result->received, result->sent);
  EXPECT_EQ(result->lost, 0);
  EXPECT_EQ(result->unexpected, 0);
  EXPECT_EQ((*second)->server().active_sessions(), 0);  // closed there
}

TEST(LoadtestGenerator, FindMaxStepsUpToTheCapWhenEveryStepIsSustained) {
  absl::StatusOr<std::unique_ptr<testing::TestServer>> server = testing::TestServer::Start({});
  ASSERT_TRUE(server.ok()) << server.status();
  Servers servers(To(**server), {(*server)->address()}, kDefaultConnections);
  LoadConfig config = ShortRun(1);
  config.ramp_s = 0.0;
  config.duration_s = 0.3;
  FindMaxOptions find_max;
  find_max.p99_ms = 1e9;  // any latency passes
  find_max.max_sessions = 3;
  find_max.settle_s = 0.0;
  std::vector<int> seen;
  absl::StatusOr<FindMaxResult> found =
      FindMax(servers, KalmanSessions(), Walk(), config, find_max,
              [&seen](int sessions, const LoadResult&, bool) { seen.push_back(sessions); });
  ASSERT_TRUE(found.ok()) << found.status();
  // 1, doubled to 2, then min(3, 4) = 3 = max_sessions: stop.
  EXPECT_THAT(found->steps, ElementsAre(Pair(1, true), Pair(2, true), Pair(3, true)));
  EXPECT_THAT(seen, ElementsAre(1, 2, 3));
  EXPECT_EQ(found->max_sustainable_sessions, 3);
  ASSERT_TRUE(found->best.has_value());
  EXPECT_EQ(found->best->admitted, 3);
  io::JsonWriter json;
  json.BeginObject();
  FindMaxJson(json, find_max, *found);
  json.EndObject();
  absl::StatusOr<io::JsonValue> report = io::ParseJson(json.Take(), "report");
  ASSERT_TRUE(report.ok()) << report.status();
  const io::JsonValue* object = report->Find("find_max");
  ASSERT_NE(object, nullptr);
  EXPECT_EQ(object->Find("max_sustainable_sessions")->number(), 3.0);
  ASSERT_EQ(object->Find("steps")->items().size(), 3u);
  EXPECT_EQ(object->Find("steps")->items()[2].Find("sessions")->number(), 3.0);
}

TEST(LoadtestGenerator, RefusesConfigsOutsideItsBoundsBeforeConnecting) {
  // Nothing listens on port 1: these fail before any connection is tried.
  client::ConnectionOptions connection;
  connection.server = "127.0.0.1:1";
  Servers servers(connection, {connection.server}, 1);
  const motion::Recording recording = Walk();
  LoadConfig config = ShortRun(0);
  EXPECT_EQ(RunLoad(servers, KalmanSessions(), recording, config).status().message(),
            "sessions: must be in [1, 5000]");
  config = ShortRun(1);
  config.duration_s = 0.0;
  EXPECT_EQ(RunLoad(servers, KalmanSessions(), recording, config).status().message(),
            "duration_s: must be in (0, 3600] s");
  config = ShortRun(1);
  config.ramp_s = 4000.0;
  EXPECT_EQ(RunLoad(servers, KalmanSessions(), recording, config).status().code(),
            absl::StatusCode::kInvalidArgument);
  config = ShortRun(1);
  config.sender_threads = 65;
  EXPECT_EQ(RunLoad(servers, KalmanSessions(), recording, config).status().message(),
            "sender_threads: must be in [1, 64]");
  config = ShortRun(1);
  config.resume.max_attempts = 1001;
  EXPECT_EQ(RunLoad(servers, KalmanSessions(), recording, config).status().code(),
            absl::StatusCode::kInvalidArgument);
  config = ShortRun(1);
  config.resume.jitter = 2.0;
  EXPECT_EQ(RunLoad(servers, KalmanSessions(), recording, config).status().message(),
            "resume: jitter must be in [0, 1]");
  motion::Recording one_frame = recording;
  one_frame.frames.resize(1);
  EXPECT_EQ(RunLoad(servers, KalmanSessions(), one_frame, ShortRun(1)).status().message(),
            "the recording has 1 frames; needs at least 2");
  FindMaxOptions find_max;
  find_max.max_sessions = 0;
  EXPECT_EQ(FindMax(servers, KalmanSessions(), recording, ShortRun(1), find_max).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(LoadtestProcessSample, CpuPerFrameIsTheWindowsCpuTimeOverTheFramesAnswered) {
  const std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  ProcessSample before;
  before.cpu_s = 2.00;
  before.at = t0;
  ProcessSample after;
  after.cpu_s = 2.45;
  after.at = t0 + std::chrono::seconds(5);
  // 0.45 s of CPU over 4500 frames: 10⁶ · 0.45 / 4500 = 100 µs per frame;
  // the same window's CPU % is 100 · 0.45 / 5 = 9 %.
  ASSERT_TRUE(CpuUsPerFrame(before, after, 4500).has_value());
  EXPECT_NEAR(*CpuUsPerFrame(before, after, 4500), 100.0, 1e-9);
  EXPECT_NEAR(*CpuPercent(before, after), 9.0, 1e-9);
  // No quotient without both samples, a later second one and a frame.
  EXPECT_FALSE(CpuUsPerFrame(std::nullopt, after, 4500).has_value());
  EXPECT_FALSE(CpuUsPerFrame(before, std::nullopt, 4500).has_value());
  EXPECT_FALSE(CpuUsPerFrame(after, before, 4500).has_value());
  EXPECT_FALSE(CpuUsPerFrame(before, after, 0).has_value());
}

TEST(LoadtestResult, CpuPerFrameIsAKeyOnlyWhenMeasured) {
  auto report_of = [](const LoadResult& result) {
    io::JsonWriter json;
    json.BeginObject();
    ResultJson(json, result);
    json.EndObject();
    absl::StatusOr<io::JsonValue> report = io::ParseJson(json.Take(), "report");
    EXPECT_TRUE(report.ok()) << report.status();
    return report.ok() ? *std::move(report) : io::JsonValue{};
  };
  LoadResult result;  // no server_pid: nothing measured
  const io::JsonValue unmeasured = report_of(result);
  EXPECT_EQ(unmeasured.Find("server_cpu_us_per_frame"), nullptr);  // absent, not null
  ASSERT_NE(unmeasured.Find("server_cpu_percent"), nullptr);       // null, as before
  EXPECT_EQ(unmeasured.Find("server_cpu_percent")->type(), io::JsonValue::Type::kNull);
  result.server_cpu_us_per_frame = 42.5;
  const io::JsonValue measured = report_of(result);
  ASSERT_NE(measured.Find("server_cpu_us_per_frame"), nullptr);
  EXPECT_EQ(measured.Find("server_cpu_us_per_frame")->number(), 42.5);
}

TEST(LoadtestConfig, OnlyServersOnThisMachineAreTargets) {
  for (const char* server : {"127.0.0.1:50051", "127.1.2.3:1", "localhost:50051", "[::1]:50051",
                             "ipv4:127.0.0.1:50051", "ipv6:[::1]:50051"}) {
    EXPECT_TRUE(CheckLoopback(server).ok()) << server;
  }
  for (const char* server : {"192.0.2.1:50051", "example.org:443", "10.0.0.1:50051"}) {
    EXPECT_EQ(CheckLoopback(server).code(), absl::StatusCode::kInvalidArgument) << server;
  }
  EXPECT_TRUE(LoadConfig{}.Validate().ok());
}

TEST(LoadtestReplay, LoopsTheRecordingWithCaptureTimesThatKeepIncreasing) {
  // Capture times 1000, 1100, 1200 µs: step 100, period 1200 − 1000 + 100 = 300.
  motion::Recording recording;
  for (int k = 0; k < 3; ++k) {
    recording.frames.push_back(motion::Frame::Zero(2, 1000 + 100 * k));
    recording.frames.back().positions_m(0, 0) = k;  // which frame it is
  }
  recording.nominal_rate_hz = 10000.0;
  const Replay replay(recording);
  EXPECT_EQ(replay.frame_count(), 3);
  // Offset 1: sequences 1, 2 are frames 1, 2; 3, 4 are frames 0, 1 of loop 1.
  EXPECT_EQ(replay.OffsetUs(1, 1), 0);
  EXPECT_EQ(replay.OffsetUs(1, 2), 100);
  EXPECT_EQ(replay.OffsetUs(1, 3), 1000 + 300 - 1100);
  EXPECT_EQ(replay.OffsetUs(1, 4), 1100 + 300 - 1100);
  EXPECT_EQ(replay.OffsetUs(1, 7), 1100 + 2 * 300 - 1100);  // loop 2, frame 1
  motion::Frame frame;
  replay.Fill(1, 3, frame);
  EXPECT_EQ(frame.positions_m(0, 0), 0.0);       // frame 0 again
  EXPECT_EQ(frame.capture_time_us, 1100 + 200);  // c[offset] + OffsetUs
}

}  // namespace
}  // namespace mocap::loadtest
