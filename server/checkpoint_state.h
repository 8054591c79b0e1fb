// CheckpointState: what Checkpoint.state carries, and its byte format.
//
// A checkpoint must let any replica resume a session with results identical
// to an uninterrupted run (design.md, "Zero-loss failover"), so it names what
// the session was opened with and holds the Refiner's own state. The bytes
// are a small versioned, checksummed envelope:
//
//   "MRCK" | u32 version | u32 payload bytes | payload | u32 CRC-32(payload)
//   payload = fields, each u32 length + bytes, in the order of the struct
//
// (integers little-endian; CRC-32 is the IEEE 802.3 polynomial 0xEDB88320,
// reflected, as zlib's crc32). Version 1's refiner_state is empty until
// pipeline::Refiner offers a serialisation (see docs/service.md); a server
// then refuses to resume from it with UNIMPLEMENTED rather than guess.
//
//   std::string bytes = EncodeCheckpointState({1, 420, 420, "cmu21", "tkf", ""});
//   absl::StatusOr<CheckpointState> back = DecodeCheckpointState(bytes);
//   back->last_sequence;  // 420
#ifndef MOCAP_SERVER_CHECKPOINT_STATE_H_
#define MOCAP_SERVER_CHECKPOINT_STATE_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace mocap::server {

inline constexpr uint32_t kCheckpointFormatVersion = 1;

struct CheckpointState {
  uint32_t version = kCheckpointFormatVersion;
  uint64_t last_sequence = 0;  // the last frame pushed into the refiner
  int64_t frames_pushed = 0;   // frames the refiner has seen
  std::string skeleton;        // built-in skeleton name of the session
  std::string method_name;     // pipeline::MethodName of the session
  std::string refiner_state;   // pipeline::Refiner's serialised state; empty in version 1
};

std::string EncodeCheckpointState(const CheckpointState& state);

// INVALID_ARGUMENT when the bytes are not a checkpoint (wrong magic,
// truncated, checksum mismatch); FAILED_PRECONDITION for a version this
// server does not read.
absl::StatusOr<CheckpointState> DecodeCheckpointState(absl::string_view bytes);

// CRC-32 (IEEE) of bytes; Crc32("123456789") == 0xCBF43926.
uint32_t Crc32(absl::string_view bytes);

}  // namespace mocap::server

#endif  // MOCAP_SERVER_CHECKPOINT_STATE_H_
