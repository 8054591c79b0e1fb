// libFuzzer target: request decoding, validation and session steps, the path
// a stream's messages take in the server (SessionReactor -> Session), in
// process, without the network.
//
// Input: a sequence of length-delimited RefineRequest messages (a varint
// byte count, then that many bytes), as a client's stream would deliver them:
// usually an open, then frames. Each is parsed (a parse failure ends the
// stream, as gRPC would with INTERNAL), handed to Session::Handle with the
// server's defaults (method "default", a checkpoint every 7 frames, 100 m
// limit); a non-OK status ends the stream like the service does. A stream
// that ends cleanly gets End (the client half-closed). The first checkpoint
// the session emitted is then resumed in a second Session with the same open,
// which gets every frame again (the resume path of the service; the resent
// ones are duplicates). A checkpoint the server made must be accepted: a
// refusal aborts, so libFuzzer reports it like a crash.
//
//   MOCAP_FUZZ_WRITE_SEEDS=DIR MOCAP_SHARED_DATA=../shared/data ./request_fuzzer -runs=0
//     writes seed streams made of real frames (CMU ASF/AMC, Kinect TSV when
//     present, else a synthetic lower6 pose) to DIR.
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "core/io/asf_amc_reader.h"
#include "core/io/kinect_tsv_reader.h"
#include "core/motion/motion.h"
#include "core/pipeline/refiner.h"
#include "core/skeleton/builtin.h"
#include "mocap/refine/v1/refiner.pb.h"
#include "proto/wire/frame_conversion.h"
#include "server/checkpoint_state.h"
#include "server/session.h"

namespace {

namespace v1 = ::mocap::refine::v1;
using mocap::server::Session;

// At most this many requests per input: a frame of cmu21 costs milliseconds
// under ASan (DE methods far more), and each input runs twice (the resume).
constexpr int kMaxRequests = 24;
constexpr uint32_t kCheckpointIntervalFrames = 7;

Session::Options ServerSessionOptions(const std::string& id) {
  Session::Options options;
  options.session_id = id;
  options.defaults.method = *mocap::pipeline::ParseMethodName("default");
  options.defaults.checkpoint_interval_frames = kCheckpointIntervalFrames;
  options.inbox_capacity = 64;
  return options;
}

// Reads a varint (at most 5 bytes, the way protobuf's delimited streams do).
bool ReadLength(const uint8_t*& data, const uint8_t* end, uint32_t& length) {
  length = 0;
  for (int shift = 0; shift < 35 && data < end; shift += 7) {
    const uint8_t byte = *data++;
    length |= static_cast<uint32_t>(byte & 0x7f) << shift;
    if ((byte & 0x80) == 0) return true;
  }
  return false;
}

std::vector<v1::RefineRequest> ParseStream(const uint8_t* data, size_t size) {
  std::vector<v1::RefineRequest> requests;
  const uint8_t* end = data + size;
  while (data < end && static_cast<int>(requests.size()) < kMaxRequests) {
    uint32_t length = 0;
    if (!ReadLength(data, end, length) || length > static_cast<size_t>(end - data)) break;
    v1::RefineRequest request;
    if (!request.ParseFromArray(data, static_cast<int>(length))) break;
    data += length;
    requests.push_back(std::move(request));
  }
  return requests;
}

// Runs requests [first, ...) through a session until one is refused;
// returns every response.
std::vector<v1::RefineResponse> Run(Session& session,
                                    const std::vector<v1::RefineRequest>& requests, size_t first) {
  std::vector<v1::RefineResponse> out;
  for (size_t i = first; i < requests.size(); ++i) {
    if (!session.Handle(requests[i], /*queue_us=*/0, out).ok()) return out;
  }
  session.End(out);
  return out;
}

void AppendDelimited(const v1::RefineRequest& request, std::string& stream) {
  const std::string bytes = request.SerializeAsString();
  uint32_t length = static_cast<uint32_t>(bytes.size());
  do {
    const uint8_t byte = static_cast<uint8_t>(length & 0x7f);
    length >>= 7;
    stream.push_back(static_cast<char>(length ? byte | 0x80 : byte));
  } while (length);
  stream += bytes;
}

void WriteSeed(const std::string& dir, const std::string& name, const v1::SessionOpen& open,
               const mocap::motion::Recording& recording, int frames) {
  std::string stream;
  v1::RefineRequest request;
  *request.mutable_open() = open;
  AppendDelimited(request, stream);
  for (int k = 0; k < frames && k < static_cast<int>(recording.frames.size()); ++k) {
    *request.mutable_frame() = mocap::wire::FrameToProto(k + 1, recording.frames[k]);
    AppendDelimited(request, stream);
  }
  std::ofstream(dir + "/" + name, std::ios::binary) << stream;
}

mocap::motion::Recording SyntheticLower6() {
  mocap::motion::Recording recording{*mocap::skeleton::BuiltIn("lower6"), {}, 30.0, "synthetic"};
  for (int k = 0; k < 40; ++k) {
    mocap::motion::Frame frame;
    frame.capture_time_us = mocap::motion::UniformTimeUs(k, 30.0);
    frame.positions_m = mocap::motion::Positions::Zero(3, 6);
    for (int j = 0; j < 6; ++j) {
      frame.positions_m.col(j) << 0.1 * (j % 2 ? 1 : -1) + 0.01 * k, 1.0 - 0.2 * (j / 2), 0.0;
    }
    frame.confidence = Eigen::VectorXd::Ones(6);
    recording.frames.push_back(frame);
  }
  return recording;
}

void WriteSeeds(const std::string& dir, const std::string& data) {
  std::vector<std::pair<std::string, mocap::motion::Recording>> recordings;
  absl::StatusOr<mocap::motion::Recording> cmu =
      mocap::io::ReadAsfAmc(data + "/cmu/asfamc/02.asf", data + "/cmu/asfamc/02_01_walk.amc");
  if (cmu.ok()) recordings.emplace_back("cmu", *std::move(cmu));
  absl::StatusOr<mocap::motion::Recording> kinect =
      mocap::io::ReadKinectTsv(data + "/kinect/kinect_v2_krajjat_sequence.tsv");
  if (kinect.ok()) recordings.emplace_back("kinect", *std::move(kinect));
  recordings.emplace_back("lower6", SyntheticLower6());

  struct Variant {
    const char* name;
    v1::Method method;
    uint32_t lag_ms;
    int frames;
  };
  // Short streams (a checkpoint every 7 frames: each seed resumes once).
  const Variant variants[] = {{"default", v1::METHOD_UNSPECIFIED, 0, 12},
                              {"default_lag", v1::METHOD_DEFAULT, 200, 12},
                              {"kf", v1::METHOD_KF, 0, 20},
                              {"tkf", v1::METHOD_TKF, 0, 12},
                              {"tkf_g_de", v1::METHOD_TKF_G_DE, 0, 8},
                              {"one_euro", v1::METHOD_ONE_EURO, 0, 12},
                              {"raw", v1::METHOD_RAW, 0, 8}};
  for (const auto& [source, recording] : recordings) {
    for (const Variant& variant : variants) {
      // DE costs too much per frame with 21+ joints under ASan.
      if (variant.method == v1::METHOD_TKF_G_DE && source != "lower6") continue;
      v1::SessionOpen open;
      open.set_skeleton(recording.skeleton.name());
      open.set_method(variant.method);
      open.set_nominal_rate_hz(recording.nominal_rate_hz);
      open.set_lag_ms(variant.lag_ms);
      open.set_seed(7);
      WriteSeed(dir, source + "_" + variant.name, open, recording, variant.frames);
    }
    // A resumed stream: open with a real checkpoint, then frames around it.
    Session session(ServerSessionOptions("seed"));
    std::string stream;
    v1::RefineRequest request;
    request.mutable_open()->set_skeleton(recording.skeleton.name());
    request.mutable_open()->set_method(v1::METHOD_KF);
    std::vector<v1::RefineRequest> requests = {request};
    for (int k = 0; k < 10 && k < static_cast<int>(recording.frames.size()); ++k) {
      *request.mutable_frame() = mocap::wire::FrameToProto(k + 1, recording.frames[k]);
      requests.push_back(request);
    }
    std::string checkpoint;
    for (const v1::RefineResponse& response : Run(session, requests, 0)) {
      if (response.has_checkpoint()) checkpoint = response.checkpoint().state();
    }
    if (checkpoint.empty()) continue;
    v1::RefineRequest open = requests[0];
    open.mutable_open()->set_resume_checkpoint(checkpoint);
    AppendDelimited(open, stream);
    for (size_t i = 5; i < requests.size(); ++i) AppendDelimited(requests[i], stream);
    std::ofstream(dir + "/" + source + "_resume", std::ios::binary) << stream;
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = std::getenv("MOCAP_FUZZ_WRITE_SEEDS");
  if (dir == nullptr) return 0;
  const char* data = std::getenv("MOCAP_SHARED_DATA");
  WriteSeeds(dir, data != nullptr ? data : "../shared/data");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<v1::RefineRequest> requests = ParseStream(data, size);
  if (requests.empty()) return 0;
  Session session(ServerSessionOptions("fuzz"));
  const std::vector<v1::RefineResponse> out = Run(session, requests, 0);
  // Resume from the first checkpoint in a new session, resending every frame
  // (the duplicates must be ignored, the rest refined).
  for (const v1::RefineResponse& response : out) {
    if (!response.has_checkpoint()) continue;
    if (!requests[0].has_open()) break;
    v1::RefineRequest open = requests[0];
    open.mutable_open()->set_resume_checkpoint(response.checkpoint().state());
    std::vector<v1::RefineRequest> resumed = requests;
    resumed[0] = std::move(open);
    Session again(ServerSessionOptions("fuzz-resumed"));
    std::vector<v1::RefineResponse> reopened;
    if (!again.Handle(resumed[0], /*queue_us=*/0, reopened).ok()) std::abort();
    (void)Run(again, resumed, 1);
    break;
  }
  return 0;
}
