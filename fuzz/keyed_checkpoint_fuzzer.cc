// libFuzzer target: resuming from a checkpoint that carries a valid MAC.
// The fuzzer holds the servers' key, so its mutations pass the HMAC and
// reach what a key does not guard against (a replica's bug, a leaked key):
// the envelope's message parser (the protobuf CheckpointState of
// proto/mocap/refine/server/checkpoint_state.proto), the session's field invariants
// (Session::Open) and Refiner::Restore. A session that resumes must then
// refine frames and end without a crash or a sanitizer report.
//
// The input edits a real checkpoint (a lower6 `default` session with a
// 200 ms lag, 20 frames in, so its window and pending inputs are full) instead
// of replacing it, so that most runs get past the first length field:
//   byte 0      how to change the payload: bit 0 = truncate to byte 1·(size/256),
//               bit 1 = append the rest of the input instead of overwriting
//   then pairs  (offset u16 little-endian, value u8): payload[offset % size] = value
// and the envelope is resealed with the key.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/base/byte_codec.h"
#include "mocap/refine/v1/refiner.pb.h"
#include "proto/wire/session_config.h"
#include "server/checkpoint_state.h"
#include "server/session.h"

namespace {

namespace v1 = ::mocap::refine::v1;
using mocap::server::Session;

const std::string& Key() {
  static const std::string* const key = new std::string("fuzzer-key-0123456789abcdef-0123456789");
  return *key;
}

Session::Options KeyedOptions() {
  Session::Options options;
  options.session_id = "fuzz";
  options.inbox_capacity = 16;
  options.checkpoint_key = Key();
  options.max_checkpoint_bytes = 1 << 20;
  return options;
}

v1::RefineRequest OpenRequest(const std::string& resume) {
  mocap::pipeline::Options options =
      mocap::pipeline::DefaultOptions(*mocap::pipeline::ParseMethodName("default"));
  options.lag_ms = 200;
  v1::RefineRequest request;
  *request.mutable_open() = mocap::wire::SessionOpenToProto("lower6", options, 0);
  request.mutable_open()->set_resume_checkpoint(resume);
  return request;
}

// A lower6 frame k: a fixed pose drifting in x, full confidence.
v1::RefineRequest FrameRequest(uint64_t k) {
  v1::RefineRequest request;
  v1::Frame* frame = request.mutable_frame();
  frame->set_sequence(k);
  frame->set_capture_time_us(static_cast<int64_t>(33333 * k));
  for (int j = 0; j < 6; ++j) {
    frame->add_positions_m(static_cast<float>(0.1 * (j % 2 ? 1 : -1) + 0.01 * k));
    frame->add_positions_m(static_cast<float>(1.0 - 0.2 * (j / 2)));
    frame->add_positions_m(0.0f);
  }
  return request;
}

// The real checkpoint's message: the bytes between the 12-byte header
// ("MRCK", version, message length) and the tag.
const std::string& RealPayload() {
  static const std::string* const payload = [] {
    Session session(KeyedOptions());
    std::vector<v1::RefineResponse> out;
    if (!session.Handle(OpenRequest(""), 0, out).ok()) __builtin_trap();
    for (uint64_t k = 1; k <= 20; ++k) {
      if (!session.Handle(FrameRequest(k), 0, out).ok()) __builtin_trap();
    }
    out.clear();
    session.AppendCheckpoint(out);
    const std::string& bytes = out.at(0).checkpoint().state();
    // A checkpoint of our own that does not resume is a bug, not a finding.
    Session check(KeyedOptions());
    std::vector<v1::RefineResponse> resumed;
    if (!check.Handle(OpenRequest(bytes), 0, resumed).ok()) __builtin_trap();
    return new std::string(bytes.substr(12, bytes.size() - 12 - 32));
  }();
  return *payload;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string payload = RealPayload();
  size_t at = 0;
  const uint8_t mode = size > 0 ? data[at++] : 0;
  if ((mode & 1u) != 0 && at < size) payload.resize((payload.size() / 256) * data[at++]);
  if ((mode & 2u) != 0) {
    payload.append(reinterpret_cast<const char*>(data + at), size - at);
  } else {
    for (; at + 3 <= size && !payload.empty(); at += 3) {
      const size_t offset =
          (static_cast<size_t>(data[at]) | (static_cast<size_t>(data[at + 1]) << 8));
      payload[offset % payload.size()] = static_cast<char>(data[at + 2]);
    }
  }
  // Reseal with the key: "MRCK" | version | message bytes | message | tag.
  mocap::base::ByteWriter envelope;
  envelope.Raw("MRCK");
  envelope.U32(mocap::server::kCheckpointFormatVersion);
  envelope.Count(payload.size());
  envelope.Raw(payload);
  std::string bytes = std::move(envelope).Release();
  bytes += mocap::server::CheckpointTag(bytes, Key());

  Session session(KeyedOptions());
  std::vector<v1::RefineResponse> out;
  if (!session.Handle(OpenRequest(bytes), 0, out).ok()) return 0;
  // Resumed: it must run. Sequences go on above any last sequence it may hold.
  for (uint64_t k = 0; k < 3; ++k) {
    out.clear();
    (void)session.Handle(FrameRequest(UINT64_MAX - 2 + k), 0, out);
  }
  out.clear();
  session.AppendCheckpoint(out);
  session.End(out);
  return 0;
}
