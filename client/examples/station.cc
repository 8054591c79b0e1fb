// A minimal capture station: connects to mocap-refine-server, opens a session
// on the lower-limb skeleton, sends one frame per sensor tick and prints the
// refined knee angles as they come back. The "sensor" here is the synthetic
// walk; a real station would read its body-tracking SDK instead.
//
//   mocap-station-example [HOST:PORT] [SECONDS]      (default 127.0.0.1:50051, 5 s)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "client/lib/refiner_client.h"
#include "core/synth/walk.h"

int main(int argc, char** argv) {
  using mocap::refine::v1::RefineResponse;
  mocap::client::ConnectionOptions connection;
  if (argc > 1) connection.server = argv[1];
  const double seconds = argc > 2 ? std::atof(argv[2]) : 5.0;

  // The "sensor": 30 frames per second of a walking body, hips/knees/ankles.
  mocap::synth::WalkOptions walk;
  walk.skeleton = "lower6";
  walk.duration_s = seconds;
  walk.rate_hz = 30.0;
  absl::StatusOr<mocap::motion::Recording> sensor = mocap::synth::Walk(walk);
  if (!sensor.ok()) {
    std::fprintf(stderr, "%s\n", sensor.status().ToString().c_str());
    return 1;
  }

  // 1. Connect (add connection.token / tls_ca_file for a secured server).
  auto client = mocap::client::RefinerClient::Connect(connection);
  if (!client.ok()) {
    std::fprintf(stderr, "%s\n", std::string(client.status().message()).c_str());
    return 1;
  }

  // 2. Open a session; results arrive on the callback, in order.
  mocap::client::SessionOptions options;
  options.skeleton = "lower6";
  options.refiner.method = mocap::pipeline::Method::kTobit;
  options.refiner.nominal_rate_hz = walk.rate_hz;
  auto session = (*client)->Open(options, [](const RefineResponse& response) {
    if (!response.has_result()) return;
    const auto& result = response.result();
    // Angles in the order SessionOpened.skeleton.angle_names lists them.
    std::printf(
        "frame %4llu  t=%.3f s  angles:", static_cast<unsigned long long>(result.sequence()),
        result.capture_time_us() * 1e-6);
    for (float angle : result.angles_deg()) std::printf(" %7.2f", angle);
    std::printf("\n");
  });
  if (!session.ok()) {
    std::fprintf(stderr, "%s\n", std::string(session.status().message()).c_str());
    return 1;
  }
  const auto& opened = (*session)->opened();
  std::printf("session %s: %d joints, method %s, angles:", opened.session_id().c_str(),
              opened.skeleton().joint_names_size(), opened.method_name().c_str());
  for (const std::string& name : opened.skeleton().angle_names()) std::printf(" %s", name.c_str());
  std::printf("\n");

  // 3. Send each frame when the sensor delivers it.
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < sensor->frame_count(); ++k) {
    const mocap::motion::Frame& frame = sensor->frames[k];
    std::this_thread::sleep_until(start + std::chrono::microseconds(frame.capture_time_us));
    if (absl::Status sent = (*session)->Send(static_cast<uint64_t>(k + 1), frame); !sent.ok()) {
      std::fprintf(stderr, "%s\n", std::string(sent.message()).c_str());
      return 1;
    }
  }

  // 4. Close: the last results arrive, then the server's final status.
  const absl::Status closed = (*session)->Close();
  if (!closed.ok()) {
    std::fprintf(stderr, "%s\n", std::string(closed.message()).c_str());
    return 1;
  }
  return 0;
}
