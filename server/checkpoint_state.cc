#include "server/checkpoint_state.h"

#include <cstdint>
#include <limits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/base/byte_codec.h"
#include "mocap/refine/server/checkpoint_state.pb.h"
#include "openssl/crypto.h"
#include "openssl/evp.h"
#include "openssl/hmac.h"
#include "openssl/sha.h"

namespace mocap::server {
namespace {

// The envelope's message (proto/mocap/refine/server/checkpoint_state.proto).
using CheckpointMessage = ::mocap::refine::server::CheckpointState;
using PendingMessage = ::mocap::refine::server::PendingInput;

constexpr absl::string_view kMagic = "MRCK";
constexpr size_t kTagBytes = 32;  // SHA-256

CheckpointMessage ToMessage(const CheckpointState& state) {
  CheckpointMessage message;
  message.set_last_sequence(state.last_sequence);
  message.set_frames_pushed(state.frames_pushed);
  message.set_skeleton(state.skeleton);
  message.set_method_name(state.method_name);
  message.set_refiner_state(state.refiner_state);
  message.set_has_last_sequence(state.has_last_sequence);
  message.set_has_last_capture_time(state.has_last_capture_time);
  message.set_last_capture_time_us(state.last_capture_time_us);
  message.set_summary(state.summary);
  for (const PendingInput& input : state.pending) {
    PendingMessage* pending = message.add_pending();
    pending->set_sequence(input.sequence);
    pending->set_problems(input.problems);
  }
  return message;
}

}  // namespace

std::string CheckpointTag(absl::string_view bytes, absl::string_view key) {
  unsigned char tag[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  if (key.empty()) {
    SHA256(data, bytes.size(), tag);
    length = SHA256_DIGEST_LENGTH;
  } else if (HMAC(EVP_sha256(), key.data(), static_cast<int>(key.size()), data, bytes.size(), tag,
                  &length) == nullptr) {
    length = 0;  // never verifies
  }
  return std::string(reinterpret_cast<const char*>(tag), length);
}

std::string EncodeCheckpointState(const CheckpointState& state, absl::string_view key) {
  const std::string message = ToMessage(state).SerializeAsString();
  base::ByteWriter out;
  out.Raw(kMagic);
  out.U32(state.version);
  out.Count(message.size());
  out.Raw(message);
  std::string bytes = std::move(out).Release();
  bytes += CheckpointTag(bytes, key);
  return bytes;
}

absl::StatusOr<CheckpointState> DecodeCheckpointState(absl::string_view bytes,
                                                      absl::string_view key) {
  auto corrupt = [](absl::string_view what) {
    return absl::InvalidArgumentError(absl::StrCat("checkpoint: ", what));
  };
  if (bytes.substr(0, kMagic.size()) != kMagic) return corrupt("not a mocap-refine checkpoint");
  base::ByteReader reader(bytes.substr(kMagic.size()));
  CheckpointState state;
  state.version = reader.U32();
  if (!reader.ok()) return corrupt("truncated or trailing bytes");
  if (state.version != kCheckpointFormatVersion) {
    return absl::InvalidArgumentError(absl::StrCat("checkpoint: format version ", state.version,
                                                   ", this server reads only ",
                                                   kCheckpointFormatVersion));
  }
  const uint32_t message_size = reader.U32();
  const absl::string_view message_bytes = reader.Raw(message_size);
  const absl::string_view tag = reader.Raw(kTagBytes);
  if (!reader.ok() || !reader.empty()) return corrupt("truncated or trailing bytes");
  const std::string expected = CheckpointTag(bytes.substr(0, bytes.size() - kTagBytes), key);
  if (expected.size() != kTagBytes || CRYPTO_memcmp(expected.data(), tag.data(), kTagBytes) != 0) {
    return corrupt(key.empty()
                       ? "checksum mismatch (or made by a server with a --checkpoint_key_file)"
                       : "authentication failed: altered, or not made with this server's "
                         "--checkpoint_key_file");
  }
  // Parsing allocates no more than the bytes hold (each pending input takes
  // at least 2 of them); a field this version does not know, or a negative
  // frame count, is a malformed payload too.
  CheckpointMessage message;
  if (message_bytes.size() > static_cast<size_t>(std::numeric_limits<int>::max()) ||
      !message.ParseFromArray(message_bytes.data(), static_cast<int>(message_bytes.size())) ||
      !message.GetReflection()->GetUnknownFields(message).empty() || message.frames_pushed() < 0) {
    return corrupt("malformed payload");
  }
  for (const PendingMessage& pending : message.pending()) {
    if (!pending.GetReflection()->GetUnknownFields(pending).empty()) {
      return corrupt("malformed payload");
    }
  }
  state.last_sequence = message.last_sequence();
  state.frames_pushed = message.frames_pushed();
  state.skeleton = std::move(*message.mutable_skeleton());
  state.method_name = std::move(*message.mutable_method_name());
  state.refiner_state = std::move(*message.mutable_refiner_state());
  state.has_last_sequence = message.has_last_sequence();
  state.has_last_capture_time = message.has_last_capture_time();
  state.last_capture_time_us = message.last_capture_time_us();
  state.summary = std::move(*message.mutable_summary());
  state.pending.reserve(static_cast<size_t>(message.pending_size()));
  for (PendingMessage& pending : *message.mutable_pending()) {
    state.pending.push_back({pending.sequence(), std::move(*pending.mutable_problems())});
  }
  return state;
}

}  // namespace mocap::server
