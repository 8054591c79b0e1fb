// The smallest complete capture station: opens a session on the first server
// of the list that answers, streams 30 Hz frames, reads the refined ones and,
// when a server is lost, resumes on the next from the last checkpoint.
//
//   station HOST:PORT[,HOST:PORT...] [SECONDS]
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "client/lib/resuming_session.h"
#include "core/synth/walk.h"

int main(int argc, char** argv) {
  namespace client = mocap::client;
  client::ConnectionOptions connection;  // .token, .tls_ca_file for a secured server
  connection.server = argc > 1 ? argv[1] : "127.0.0.1:50051";
  client::FailoverOptions failover;
  failover.servers = client::SplitServers(connection.server);
  failover.open_timeout_s = 10.0;  // give up if no server answers within 10 s

  // The sensor: a synthetic walk stands in for the body-tracking SDK.
  mocap::synth::WalkOptions walk;
  walk.skeleton = "lower6";
  walk.duration_s = argc > 2 ? std::atof(argv[2]) : 3.0;
  walk.rate_hz = 30.0;
  absl::StatusOr<mocap::motion::Recording> sensor = mocap::synth::Walk(walk);
  if (!sensor.ok()) return std::fprintf(stderr, "%s\n", sensor.status().ToString().c_str()), 1;

  // Open; results (and checkpoints, and the summary) arrive on the callback.
  client::SessionOptions options;
  options.skeleton = "lower6";
  options.refiner.nominal_rate_hz = walk.rate_hz;
  options.checkpoint_interval_frames = 30;  // a resume repeats at most 1 s of frames
  std::atomic<int> refined{0};
  auto session = client::ResumingSession::Open(
      connection, failover, options, [&refined](const mocap::refine::v1::RefineResponse& r) {
        if (!r.has_result()) return;
        if (++refined % 30 != 0) return;
        std::printf("frame %d, angles (deg):", static_cast<int>(r.result().sequence()));
        for (float angle : r.result().angles_deg()) std::printf(" %.1f", angle);
        std::printf("\n");
        std::fflush(stdout);
      });
  if (!session.ok()) return std::fprintf(stderr, "%s\n", session.status().ToString().c_str()), 1;

  // Stream each frame when the sensor delivers it; Send resumes after a loss.
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < sensor->frame_count(); ++k) {
    std::this_thread::sleep_until(start +
                                  std::chrono::microseconds(sensor->frames[k].capture_time_us));
    absl::Status sent = (*session)->Send(k + 1, sensor->frames[k]);
    if (!sent.ok()) return std::fprintf(stderr, "%s\n", sent.ToString().c_str()), 1;
  }
  absl::Status closed = (*session)->Close();  // the last results, then the summary
  if (!closed.ok()) return std::fprintf(stderr, "%s\n", closed.ToString().c_str()), 1;
  std::printf("station: %d frames sent, %d refined, resumed %d time(s), finished on %s\n",
              sensor->frame_count(), refined.load(), (*session)->reconnects(),
              (*session)->server().c_str());
  return refined == sensor->frame_count() ? 0 : 1;
}
