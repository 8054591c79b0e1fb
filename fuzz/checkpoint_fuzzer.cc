// libFuzzer target: checkpoint decoding. The bytes go to the server's
// envelope decoder twice: as they are, and resealed as an unkeyed envelope
// (their SHA-256 tag recomputed) so mutations reach the envelope's message
// (the protobuf CheckpointState) behind the tag. They go to Refiner::Restore
// twice too: as they are, and "resealed" (their FNV-1a-64 checksum
// recomputed) so mutations reach the payload parser behind the checksum. A
// restored refiner must then run.
//
//   MOCAP_FUZZ_WRITE_SEEDS=DIR ./checkpoint_fuzzer -runs=0   # writes real checkpoints to DIR
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "core/pipeline/refiner.h"
#include "core/skeleton/builtin.h"
#include "server/checkpoint_state.h"

namespace {

using mocap::pipeline::Refiner;

mocap::pipeline::Options SessionOptions(const char* method, int lag_ms) {
  mocap::pipeline::Options options =
      mocap::pipeline::DefaultOptions(*mocap::pipeline::ParseMethodName(method));
  options.lag_ms = lag_ms;
  return options;
}

// A deterministic frame k of a lower6 pose (no RNG needed).
mocap::motion::Frame FrameAt(int k) {
  mocap::motion::Frame frame;
  frame.capture_time_us = 33333 * k;
  frame.positions_m = mocap::motion::Positions::Zero(3, 6);
  for (int j = 0; j < 6; ++j) {
    frame.positions_m.col(j) << 0.1 * (j % 2 ? 1 : -1) + 0.01 * k, 1.0 - 0.2 * (j / 2), 0.0;
  }
  frame.confidence = Eigen::VectorXd::Ones(6);
  return frame;
}

void Reseal(std::string& bytes) {
  if (bytes.size() < 8) return;
  uint64_t hash = 0xcbf29ce484222325ULL;
  for (size_t i = 0; i < bytes.size() - 8; ++i) {
    hash ^= static_cast<unsigned char>(bytes[i]);
    hash *= 0x100000001b3ULL;
  }
  for (int i = 0; i < 8; ++i) bytes[bytes.size() - 8 + i] = static_cast<char>(hash >> (8 * i));
}

// "MRCK" | version | length | message | tag: the tag recomputed (no key).
void ResealEnvelope(std::string& bytes) {
  if (bytes.size() < 4 + 4 + 4 + 32) return;
  bytes.resize(bytes.size() - 32);
  bytes += mocap::server::CheckpointTag(bytes, "");
}

void RunRestored(absl::StatusOr<Refiner>& refiner) {
  if (!refiner.ok()) return;
  std::vector<mocap::pipeline::RefinedFrame> out;
  for (int k = 0; k < 3; ++k) (void)refiner->Push(1000 + k, FrameAt(1000 + k), out);
  refiner->Flush(out);
}

const mocap::skeleton::Skeleton& Lower6() {
  static const mocap::skeleton::Skeleton* skeleton =
      new mocap::skeleton::Skeleton(*mocap::skeleton::BuiltIn("lower6"));
  return *skeleton;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = std::getenv("MOCAP_FUZZ_WRITE_SEEDS");
  if (dir == nullptr) return 0;
  int n = 0;
  for (const auto& [method, lag] :
       std::vector<std::pair<const char*, int>>{{"default", 200}, {"default", 0}, {"tkf", 0}}) {
    absl::StatusOr<Refiner> refiner = Refiner::Create(Lower6(), SessionOptions(method, lag));
    std::vector<mocap::pipeline::RefinedFrame> out;
    for (int k = 0; k < 40; ++k) (void)refiner->Push(k + 1, FrameAt(k), out);
    std::ofstream(std::string(dir) + "/seed" + std::to_string(n++), std::ios::binary)
        << refiner->SerializeState();
    // The same state in the server's envelope, as a session would send it.
    mocap::server::CheckpointState state;
    state.last_sequence = 40;
    state.frames_pushed = 40;
    state.skeleton = "lower6";
    state.method_name = method;
    state.refiner_state = refiner->SerializeState();
    state.has_last_sequence = true;
    state.pending = {{40, ""}};
    std::ofstream(std::string(dir) + "/seed" + std::to_string(n++), std::ios::binary)
        << mocap::server::EncodeCheckpointState(state);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  (void)mocap::server::DecodeCheckpointState(bytes);
  std::string envelope = bytes;
  ResealEnvelope(envelope);
  (void)mocap::server::DecodeCheckpointState(envelope);
  static const mocap::pipeline::Options kLag = SessionOptions("default", 200);
  static const mocap::pipeline::Options kTkf = SessionOptions("tkf", 0);
  for (const mocap::pipeline::Options* options : {&kLag, &kTkf}) {
    absl::StatusOr<Refiner> as_is = Refiner::Restore(Lower6(), *options, bytes);
    RunRestored(as_is);
    std::string resealed = bytes;
    Reseal(resealed);
    absl::StatusOr<Refiner> forged = Refiner::Restore(Lower6(), *options, resealed);
    RunRestored(forged);
  }
  return 0;
}
