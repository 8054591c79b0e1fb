// CheckpointState: what Checkpoint.state carries, and its byte format.
//
// A checkpoint must let any replica resume a session with results identical
// to an uninterrupted run (design.md, "Zero-loss failover"), so it names what
// the session was opened with and holds the Refiner's own state
// (pipeline::Refiner::SerializeState, itself versioned, checksummed and bound
// to the skeleton and options) and the session's own counters. The bytes
// are a small versioned, authenticated envelope around a protobuf message:
//
//   "MRCK" | u32 version | u32 message bytes | message | 32-byte tag
//   message = mocap.refine.server.CheckpointState
//             (proto/mocap/refine/server/checkpoint_state.proto: last_sequence,
//             frames_pushed, skeleton, method_name, refiner_state, the
//             has_last_sequence / has_last_capture_time bools,
//             last_capture_time_us, summary, repeated pending {sequence, problems})
//   tag = HMAC-SHA256(key, everything before it) with the servers' shared key
//         (--checkpoint_key_file), SHA-256(everything before it) without one
//
// (integers little-endian, in the byte codec of core/base/byte_codec.h; HMAC
// and SHA-256 from OpenSSL's libcrypto). The message's length is kept so that
// a truncated or extended checkpoint is named as such rather than as a tag
// mismatch. A client cannot forge a checkpoint for a server with a key (an
// unkeyed checksum could be recomputed by anyone); without a key the tag only
// detects corruption. A keyed server refuses unkeyed checkpoints and those of
// another key alike. Versions 1 (no refiner state), 2 (CRC-32) and 3 (the
// fields in a hand-written layout instead of the message) are no longer read;
// any version but this one is refused with INVALID_ARGUMENT.
//
//   CheckpointState state;  state.last_sequence = 420;  state.skeleton = "cmu21";
//   std::string bytes = EncodeCheckpointState(state);
//   absl::StatusOr<CheckpointState> back = DecodeCheckpointState(bytes);
//   back->last_sequence;  // 420
#ifndef MOCAP_SERVER_CHECKPOINT_STATE_H_
#define MOCAP_SERVER_CHECKPOINT_STATE_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace mocap::server {

// 4: the session fields as a protobuf message (3 laid them out by hand).
inline constexpr uint32_t kCheckpointFormatVersion = 4;
// A checkpoint key shorter than this is refused (HMAC-SHA256's block is 64
// bytes; 32 random bytes are its full strength).
inline constexpr size_t kMinCheckpointKeyBytes = 32;

// An input whose refined frame the lag window still holds: its problems are
// attached to that result when it comes out.
struct PendingInput {
  uint64_t sequence = 0;
  std::string problems;  // serialised v1::InputProblems
};

struct CheckpointState {
  uint32_t version = kCheckpointFormatVersion;
  uint64_t last_sequence = 0;          // the last frame pushed into the refiner
  int64_t frames_pushed = 0;           // frames the refiner has seen
  std::string skeleton;                // built-in skeleton name of the session
  std::string method_name;             // pipeline::MethodName of the session
  std::string refiner_state;           // pipeline::Refiner::SerializeState()
  bool has_last_sequence = false;      // a frame was pushed (last_sequence is meaningful)
  bool has_last_capture_time = false;  // likewise for last_capture_time_us
  int64_t last_capture_time_us = 0;    // of the last frame pushed (time_not_increasing)
  std::string summary;                 // serialised v1::SessionSummary so far
  std::vector<PendingInput> pending;   // inputs not yet answered (lag window), oldest first
};

// key: the servers' shared HMAC key; empty = none (SHA-256 only).
std::string EncodeCheckpointState(const CheckpointState& state, absl::string_view key = {});

// INVALID_ARGUMENT when the bytes are not a checkpoint (wrong magic,
// truncated, a tag that does not verify under `key`, a message that does not
// parse, has fields this version does not know, or a negative frames_pushed)
// or of a version this server does not read (older or newer). The fields'
// invariants against the session (skeleton, counts, pending order) are
// Session::Open's to check.
absl::StatusOr<CheckpointState> DecodeCheckpointState(absl::string_view bytes,
                                                      absl::string_view key = {});

// The envelope's tag of bytes: HMAC-SHA256(key, bytes), or SHA-256(bytes)
// for an empty key (32 bytes).
std::string CheckpointTag(absl::string_view bytes, absl::string_view key);

}  // namespace mocap::server

#endif  // MOCAP_SERVER_CHECKPOINT_STATE_H_
