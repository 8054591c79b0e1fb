// mocap-refine stream: plays a recording to mocap-refine-server as a capture
// station would (paced by its timestamps, or as fast as possible), collects
// the refined frames, and reports frames, end-to-end latency and, when noise
// was added to a clean input, the error table against the truth.
//
//   mocap-refine stream --server 127.0.0.1:50051 --input synthetic:20 --rate 30
//       --noise dmocap --seed 7 --method default --output refined.csv --json summary.json
//
// Latency is open-loop: from the frame's intended send time (start + its
// capture time offset) to the arrival of its result, so a slow server shows
// up as growing latency rather than as a slower sender. Output files hold only
// what follows from the input and the options (no clock readings), so equal
// runs write byte-identical files; latencies are printed, not written.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/synchronization/mutex.h"
#include "client/cli/commands.h"
#include "client/cli/evaluation.h"
#include "client/cli/flags.h"
#include "client/cli/recording_flags.h"
#include "client/cli/streaming_flags.h"
#include "client/lib/refiner_client.h"
#include "client/lib/resuming_session.h"
#include "core/angles/joint_angles.h"
#include "core/io/csv.h"
#include "core/io/json_writer.h"
#include "core/io/mot_writer.h"
#include "core/io/text_file.h"
#include "core/io/trc_writer.h"
#include "core/metrics/angle_errors.h"
#include "core/metrics/bone_length_errors.h"
#include "core/metrics/position_errors.h"
#include "core/pipeline/batch.h"
#include "core/skeleton/builtin.h"
#include "proto/wire/frame_conversion.h"

namespace mocap::cli {
namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = ::mocap::refine::v1;

int Fail(const absl::Status& status) {
  std::fprintf(stderr, "mocap-refine stream: %s\n", std::string(status.message()).c_str());
  return status.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

// What the reader thread collects, by frame index (sequence - 1).
struct Collected {
  absl::Mutex mutex;
  std::vector<std::optional<pipeline::RefinedFrame>> frames ABSL_GUARDED_BY(mutex);
  std::vector<Clock::time_point> received ABSL_GUARDED_BY(mutex);
  int results ABSL_GUARDED_BY(mutex) = 0;
  int checkpoints ABSL_GUARDED_BY(mutex) = 0;
  int unexpected ABSL_GUARDED_BY(mutex) = 0;  // results for frames never sent or twice
  std::optional<v1::SessionSummary> summary ABSL_GUARDED_BY(mutex);
};

// The errors of one estimate against the truth.
struct Errors {
  double joint_rmse_m = 0.0;
  double mpjpe_m = 0.0;
  double bone_rmse_m = 0.0;
  double bone_sd_m = 0.0;
  double angle_rmse_deg = 0.0;  // mean over the skeleton's angles (NaN: none)
};

Eigen::MatrixXd AnglesOf(const motion::Recording& recording, const angles::JointAngles& angles) {
  Eigen::MatrixXd out(recording.frame_count(), angles.angle_count());
  Eigen::VectorXd row(angles.angle_count());
  for (int k = 0; k < recording.frame_count(); ++k) {
    angles.Compute(recording.frames[k].positions_m, row);
    out.row(k) = row.transpose();
  }
  return out;
}

absl::StatusOr<Errors> Compare(const motion::Recording& estimate, const EvalCase& truth,
                               const angles::JointAngles& angles) {
  absl::StatusOr<metrics::PositionErrors> positions =
      metrics::ComparePositions(estimate, truth.clean);
  if (!positions.ok()) return positions.status();
  absl::StatusOr<metrics::BoneLengthErrors> bones =
      metrics::CompareBoneLengths(estimate, truth.true_bone_lengths_m);
  if (!bones.ok()) return bones.status();
  Errors errors{positions->per_coordinate_rmse_m, positions->mpjpe_m, bones->rmse_m,
                bones->mean_sd_m, std::nan("")};
  if (angles.angle_count() > 0) {
    absl::StatusOr<metrics::AngleErrors> angle_errors =
        metrics::CompareAngles(AnglesOf(estimate, angles), truth.true_angles_deg);
    if (!angle_errors.ok()) return angle_errors.status();
    errors.angle_rmse_deg = angle_errors->mean_rmse_deg;
  }
  return errors;
}

absl::Status WritePositions(const std::string& path, const motion::Recording& recording) {
  if (absl::EndsWithIgnoreCase(path, ".trc")) return io::WriteTrc(path, recording);
  if (absl::EndsWithIgnoreCase(path, ".csv")) return io::WriteCsv(path, recording);
  return absl::InvalidArgumentError(absl::StrCat("--output ", path, ": expected .csv or .trc"));
}

absl::Status WriteAngles(const std::string& path, const v1::SessionOpened& opened,
                         const std::vector<pipeline::RefinedFrame>& frames) {
  std::vector<std::string> names(opened.skeleton().angle_names().begin(),
                                 opened.skeleton().angle_names().end());
  std::vector<double> time_s;
  Eigen::MatrixXd values(static_cast<Eigen::Index>(frames.size()),
                         static_cast<Eigen::Index>(names.size()));
  for (size_t k = 0; k < frames.size(); ++k) {
    time_s.push_back(static_cast<double>(frames[k].capture_time_us) * 1e-6);
    for (size_t a = 0; a < names.size(); ++a) {
      values(k, a) = static_cast<Eigen::Index>(a) < frames[k].angles_deg.size()
                         ? frames[k].angles_deg[a]
                         : std::nan("");
    }
  }
  if (absl::EndsWithIgnoreCase(path, ".mot")) return io::WriteMot(path, names, time_s, values);
  if (absl::EndsWithIgnoreCase(path, ".csv")) return io::WriteTable(path, names, time_s, values);
  return absl::InvalidArgumentError(
      absl::StrCat("--angles_output ", path, ": expected .csv or .mot"));
}

void ErrorsJson(io::JsonWriter& json, const Errors& errors) {
  json.BeginObject();
  json.Key("joint_rmse_m").Number(errors.joint_rmse_m);
  json.Key("mpjpe_m").Number(errors.mpjpe_m);
  json.Key("bone_rmse_m").Number(errors.bone_rmse_m);
  json.Key("bone_sd_m").Number(errors.bone_sd_m);
  json.Key("angle_mean_rmse_deg").Number(errors.angle_rmse_deg);
  json.EndObject();
}

}  // namespace

int RunStream(int argc, char** argv) {
  FlagSet flags("stream",
                "Streams a recording through mocap-refine-server as a capture station would.");
  AddConnectionFlags(flags);
  flags.Add("input", "SPEC",
            "recording spec: FILE.bvh, FILE.csv, FILE.tsv, A.asf+M.amc, synthetic[:S]",
            "synthetic");
  AddRecordingFlags(flags);
  flags.Add("rate", "HZ", "decimate to this rate (0: native)", "0");
  flags.Add("noise", "MODEL", "awgn | dmocap | none (with noise, the clean input is the truth)",
            "none");
  flags.Add("sigma", "M", "AWGN standard deviation per axis, metres", "0.07");
  flags.Add("seed", "N", "noise seed, and the session's seed", "1");
  flags.Add("method", "NAME", "refinement method (the eval names)", "default");
  flags.Add("lag_ms", "N", "fixed-lag smoothing for the methods that support it", "0");
  flags.Add(
      "sensor", "NAME",
      "SessionOpen.sensor: the sensor profile the session starts from (kinect_v2, "
      "azure_kinect, orbbec, optical, awgn; default: the skeleton's own, the server's choice)");
  flags.Add("output", "FILE", "refined positions, .csv or .trc (OpenSim)");
  flags.Add("angles_output", "FILE", "refined joint angles, .csv or .mot (OpenSim)");
  flags.Add("json", "FILE", "summary as JSON (no clock readings)");
  flags.Add("checkpoint_interval_frames", "N",
            "ask for a checkpoint every N frames (0: the server's default); frames after the "
            "last one are kept for a resend",
            "0");
  flags.Add("max_reconnects", "N",
            "attempts per broken stream to resume on the --server list (comma-separated) before "
            "giving up",
            "20");
  flags.AddSwitch("as_fast_as_possible", "send without pacing by the recording's timestamps");
  flags.AddSwitch("quiet", "no progress line");
  if (absl::Status parsed = flags.Parse(argc, argv); !parsed.ok()) return Fail(parsed);
  if (flags.help_requested()) {
    std::printf("%s", flags.Usage().c_str());
    return 0;
  }

  // The whole-recording methods need every frame before the first result:
  // they are not a stream's.
  if (pipeline::IsOfflineMethodName(*flags.Get("method"))) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--method ", *flags.Get("method"),
                     " is a whole-recording method, not a streaming one: it is available through "
                     "`mocap-refine refine --method ",
                     *flags.Get("method"), "`")));
  }

  EvalSetup setup;
  setup.inputs = {*flags.Get("input")};
  absl::StatusOr<std::optional<double>> rate = flags.GetDouble("rate");
  absl::StatusOr<std::optional<double>> sigma = flags.GetDouble("sigma");
  absl::StatusOr<std::optional<int64_t>> seed = flags.GetInt("seed");
  absl::StatusOr<std::optional<int64_t>> lag = flags.GetInt("lag_ms");
  absl::StatusOr<std::optional<int64_t>> checkpoint_interval =
      flags.GetInt("checkpoint_interval_frames");
  absl::StatusOr<std::optional<int64_t>> max_reconnects = flags.GetInt("max_reconnects");
  for (const absl::Status& s : {rate.status(), sigma.status(), seed.status(), lag.status(),
                                checkpoint_interval.status(), max_reconnects.status()}) {
    if (!s.ok()) return Fail(s);
  }
  absl::StatusOr<noise::NoiseModel> model = noise::ParseNoiseModel(*flags.Get("noise"));
  if (!model.ok()) return Fail(model.status());
  setup.rate_hz = rate->value_or(0.0);
  setup.noise.model = *model;
  setup.noise.awgn.sigma_m = sigma->value_or(0.07);
  setup.seed = static_cast<uint64_t>(seed->value_or(1));
  absl::StatusOr<io::LoadOptions> load = ReadRecordingFlags(flags);
  if (!load.ok()) return Fail(load.status());
  setup.load = *std::move(load);
  if (pipeline::IsOfflineMethodName(*flags.Get("method"))) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--method ", *flags.Get("method"),
                     " needs the whole recording at once; a stream has "
                     "one frame at a time. Use `mocap-refine refine --method ",
                     *flags.Get("method"), "` (in process, no server)")));
  }
  const bool truth_known = *model != noise::NoiseModel::kNone;
  absl::StatusOr<pipeline::MethodChoice> method = pipeline::ParseMethodName(*flags.Get("method"));
  if (!method.ok()) return Fail(method.status());
  if (lag->value_or(0) < 0) return Fail(absl::InvalidArgumentError("--lag_ms: must be >= 0"));

  absl::StatusOr<std::vector<EvalCase>> cases = PrepareCases(setup);
  if (!cases.ok()) return Fail(cases.status());
  const EvalCase& input = cases->front();
  const motion::Recording& noisy = input.noisy;
  if (!skeleton::BuiltIn(noisy.skeleton.name()).ok()) {
    return Fail(absl::InvalidArgumentError(absl::StrCat(
        input.spec, " has skeleton '", noisy.skeleton.name(),
        "'; the server refines built-in skeletons only (cmu21, lower6, kinect_v2, azure_kinect)")));
  }

  absl::StatusOr<client::ConnectionOptions> connection_or = ConnectionFromFlags(flags);
  if (!connection_or.ok()) return Fail(connection_or.status());
  const client::ConnectionOptions& connection = *connection_or;
  client::SessionOptions session_options =
      SessionOptionsFor(input, *method, setup.seed, static_cast<int>(lag->value_or(0)));
  session_options.sensor = flags.Get("sensor").value_or("");  // the server validates it
  if (checkpoint_interval->value_or(0) < 0 || checkpoint_interval->value_or(0) > 1000000) {
    return Fail(absl::InvalidArgumentError("--checkpoint_interval_frames: must be in [0, 1e6]"));
  }
  session_options.checkpoint_interval_frames =
      static_cast<uint32_t>(checkpoint_interval->value_or(0));
  // Failover: --server may list replicas; a broken stream resumes on the
  // next one from the last checkpoint (client/lib/resuming_session.h).
  client::FailoverOptions failover;
  failover.servers = client::SplitServers(connection.server);
  failover.max_attempts = static_cast<int>(max_reconnects->value_or(20));
  failover.connect_timeout_s = std::min(connection.connect_timeout_s, failover.connect_timeout_s);
  // --connect_timeout_s bounds the whole of the first connection, over every
  // attempt and server.
  failover.open_timeout_s = connection.connect_timeout_s;
  failover.jitter_seed = setup.seed;

  const int frame_count = noisy.frame_count();
  Collected collected;
  {
    absl::MutexLock lock(&collected.mutex);
    collected.frames.resize(frame_count);
    collected.received.resize(frame_count);
  }
  auto on_response = [&collected, frame_count](const v1::RefineResponse& response) {
    const Clock::time_point now = Clock::now();
    absl::MutexLock lock(&collected.mutex);
    if (response.has_result()) {
      const uint64_t sequence = response.result().sequence();
      if (sequence < 1 || sequence > static_cast<uint64_t>(frame_count) ||
          collected.frames[sequence - 1].has_value()) {
        ++collected.unexpected;
        return;
      }
      collected.frames[sequence - 1] = wire::RefinedFrameFromProto(response.result());
      collected.received[sequence - 1] = now;
      ++collected.results;
    } else if (response.has_checkpoint()) {
      ++collected.checkpoints;
    } else if (response.has_summary()) {
      collected.summary = response.summary();
    }
  };
  absl::StatusOr<std::unique_ptr<client::ResumingSession>> session =
      client::ResumingSession::Open(connection, failover, session_options, on_response);
  if (!session.ok()) return Fail(session.status());
  const v1::SessionOpened opened = (*session)->opened();

  // Send, paced by the capture times (open loop) unless told otherwise.
  const bool paced = !flags.Switch("as_fast_as_possible");
  const bool progress = !flags.Switch("quiet");
  std::vector<Clock::time_point> intended(frame_count);
  const Clock::time_point start = Clock::now();
  Clock::time_point next_progress = start + std::chrono::seconds(1);
  const int64_t first_time_us = noisy.frames.front().capture_time_us;
  for (int k = 0; k < frame_count; ++k) {
    if (paced) {
      intended[k] =
          start + std::chrono::microseconds(noisy.frames[k].capture_time_us - first_time_us);
      std::this_thread::sleep_until(intended[k]);
    } else {
      intended[k] = Clock::now();
    }
    if (absl::Status sent = (*session)->Send(static_cast<uint64_t>(k + 1), noisy.frames[k]);
        !sent.ok()) {
      if (progress) std::fprintf(stderr, "\n");
      return Fail(sent);
    }
    if (progress && Clock::now() >= next_progress) {
      next_progress += std::chrono::seconds(1);
      absl::MutexLock lock(&collected.mutex);
      std::fprintf(stderr, "\rstream: sent %d/%d frames, %d refined", k + 1, frame_count,
                   collected.results);
    }
  }
  const absl::Status closed = (*session)->Close();
  if (progress)
    std::fprintf(stderr, "\rstream: sent %d/%d frames%20s\n", frame_count, frame_count, "");
  if (!closed.ok()) return Fail(closed);

  absl::MutexLock lock(&collected.mutex);
  if (collected.results != frame_count || collected.unexpected > 0) {
    return Fail(absl::InternalError(absl::StrCat("the server returned ", collected.results,
                                                 " results for ", frame_count, " frames (",
                                                 collected.unexpected, " unexpected)")));
  }
  std::vector<pipeline::RefinedFrame> refined;
  refined.reserve(frame_count);
  std::vector<double> latency_ms;
  Clock::time_point last_received = start;
  for (int k = 0; k < frame_count; ++k) {
    refined.push_back(*collected.frames[k]);
    latency_ms.push_back(
        std::chrono::duration<double, std::milli>(collected.received[k] - intended[k]).count());
    last_received = std::max(last_received, collected.received[k]);
  }
  std::sort(latency_ms.begin(), latency_ms.end());
  const motion::Recording estimate = pipeline::ToRecording(refined, noisy);

  if (flags.Has("output")) {
    if (absl::Status written = WritePositions(*flags.Get("output"), estimate); !written.ok()) {
      return Fail(written);
    }
  }
  if (flags.Has("angles_output")) {
    if (absl::Status written = WriteAngles(*flags.Get("angles_output"), opened, refined);
        !written.ok()) {
      return Fail(written);
    }
  }

  std::optional<Errors> raw_errors;
  std::optional<Errors> refined_errors;
  if (truth_known) {
    absl::StatusOr<angles::JointAngles> angles =
        angles::JointAngles::Create(input.clean.skeleton, {});
    if (!angles.ok()) return Fail(angles.status());
    absl::StatusOr<Errors> raw = Compare(noisy, input, *angles);
    if (!raw.ok()) return Fail(raw.status());
    absl::StatusOr<Errors> errors = Compare(estimate, input, *angles);
    if (!errors.ok()) return Fail(errors.status());
    raw_errors = *raw;
    refined_errors = *errors;
  }

  const double elapsed_s = std::chrono::duration<double>(last_received - start).count();
  std::printf("streamed %d frames of %s (%s, %.6g Hz) to %s: method %s, session %s\n", frame_count,
              input.spec.c_str(), noisy.skeleton.name().c_str(), noisy.nominal_rate_hz,
              connection.server.c_str(), opened.method_name().c_str(), opened.session_id().c_str());
  if ((*session)->reconnects() > 0) {
    std::printf("  resumed %d time(s) from checkpoints; finished on %s\n", (*session)->reconnects(),
                (*session)->server().c_str());
  }
  std::printf("  results %d, checkpoints %d, duplicates ignored %llu, missing joint-frames %llu\n",
              collected.results, collected.checkpoints,
              static_cast<unsigned long long>(
                  collected.summary ? collected.summary->duplicates_ignored() : 0),
              static_cast<unsigned long long>(
                  collected.summary ? collected.summary->missing_joint_frames() : 0));
  std::printf("  %s, %.1f frames/s\n", paced ? "paced by the capture times" : "as fast as possible",
              elapsed_s > 0 ? frame_count / elapsed_s : 0.0);
  std::printf("  latency (intended send -> result) ms: %s\n",
              loadtest::LatencyLine(latency_ms).c_str());
  if (truth_known) {
    std::printf("\n  %-24s %10s %10s\n", "against the truth", "raw", "refined");
    auto row = [](const char* name, double raw, double refined, double scale) {
      std::printf("  %-24s %10.3f %10.3f\n", name, raw * scale, refined * scale);
    };
    row("joint RMSE (cm)", raw_errors->joint_rmse_m, refined_errors->joint_rmse_m, 100.0);
    row("MPJPE (cm)", raw_errors->mpjpe_m, refined_errors->mpjpe_m, 100.0);
    row("bone-length RMSE (cm)", raw_errors->bone_rmse_m, refined_errors->bone_rmse_m, 100.0);
    row("bone-length SD (cm)", raw_errors->bone_sd_m, refined_errors->bone_sd_m, 100.0);
    row("angle RMSE, mean (deg)", raw_errors->angle_rmse_deg, refined_errors->angle_rmse_deg, 1.0);
  }

  if (flags.Has("json")) {
    io::JsonWriter json;
    json.BeginObject();
    json.Key("input").String(input.spec);
    json.Key("skeleton").String(noisy.skeleton.name());
    json.Key("rate_hz").Number(noisy.nominal_rate_hz);
    json.Key("noise").String(noise::NoiseModelName(*model));
    json.Key("seed").Number(static_cast<double>(setup.seed));
    json.Key("method").String(opened.method_name());
    json.Key("lag_ms").Number(static_cast<double>(opened.lag_ms()));
    json.Key("sensor").String(opened.sensor());
    json.Key("frames").Number(frame_count);
    json.Key("results").Number(collected.results);
    json.Key("checkpoints").Number(collected.checkpoints);
    if (collected.summary.has_value()) {
      json.Key("duplicates_ignored")
          .Number(static_cast<double>(collected.summary->duplicates_ignored()));
      json.Key("missing_joint_frames")
          .Number(static_cast<double>(collected.summary->missing_joint_frames()));
    }
    if (truth_known) {
      json.Key("raw");
      ErrorsJson(json, *raw_errors);
      json.Key("refined");
      ErrorsJson(json, *refined_errors);
    }
    json.EndObject();
    if (absl::Status written = io::WriteTextFile(*flags.Get("json"), json.Take() + "\n");
        !written.ok())
      return Fail(written);
  }
  return 0;
}

}  // namespace mocap::cli
