#include "server/checkpoint_state.h"

#include <array>
#include <cstdint>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "openssl/crypto.h"
#include "openssl/evp.h"
#include "openssl/hmac.h"
#include "openssl/sha.h"

namespace mocap::server {
namespace {

constexpr absl::string_view kMagic = "MRCK";

std::array<uint32_t, 256> MakeCrcTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t n = 0; n < 256; ++n) {
    uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[n] = c;
  }
  return table;
}

void PutU32(uint32_t value, std::string& out) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xFFu));
}

void PutU64(uint64_t value, std::string& out) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((value >> (8 * i)) & 0xFFu));
}

void PutField(absl::string_view bytes, std::string& out) {
  PutU32(static_cast<uint32_t>(bytes.size()), out);
  out.append(bytes.data(), bytes.size());
}

// Reads from the front of a string_view, failing softly on truncation.
class Reader {
 public:
  explicit Reader(absl::string_view bytes) : bytes_(bytes) {}
  bool U32(uint32_t& value) {
    uint64_t wide = 0;
    if (!Unsigned(4, wide)) return false;
    value = static_cast<uint32_t>(wide);
    return true;
  }
  bool U64(uint64_t& value) { return Unsigned(8, value); }
  bool Field(std::string& value) {
    uint32_t size = 0;
    if (!U32(size) || bytes_.size() < size) return false;
    value.assign(bytes_.data(), size);
    bytes_.remove_prefix(size);
    return true;
  }
  bool Bytes(size_t size, absl::string_view& value) {
    if (bytes_.size() < size) return false;
    value = bytes_.substr(0, size);
    bytes_.remove_prefix(size);
    return true;
  }
  bool empty() const { return bytes_.empty(); }

 private:
  bool Unsigned(int width, uint64_t& value) {
    if (bytes_.size() < static_cast<size_t>(width)) return false;
    value = 0;
    for (int i = 0; i < width; ++i) {
      value |= static_cast<uint64_t>(static_cast<unsigned char>(bytes_[i])) << (8 * i);
    }
    bytes_.remove_prefix(width);
    return true;
  }
  absl::string_view bytes_;
};

constexpr size_t kTagBytes = 32;  // SHA-256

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

uint32_t Crc32(absl::string_view bytes) {
  static const std::array<uint32_t, 256> kTable = MakeCrcTable();
  uint32_t crc = 0xFFFFFFFFu;
  for (char c : bytes) crc = kTable[(crc ^ static_cast<unsigned char>(c)) & 0xFFu] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

std::string EncodeCheckpointState(const CheckpointState& state, absl::string_view key) {
  std::string payload;
  PutU64(state.last_sequence, payload);
  PutU64(static_cast<uint64_t>(state.frames_pushed), payload);
  PutField(state.skeleton, payload);
  PutField(state.method_name, payload);
  PutField(state.refiner_state, payload);
  PutU32((state.has_last_sequence ? 1u : 0u) | (state.has_last_capture_time ? 2u : 0u), payload);
  PutU64(static_cast<uint64_t>(state.last_capture_time_us), payload);
  PutField(state.summary, payload);
  PutU32(static_cast<uint32_t>(state.pending.size()), payload);
  for (const PendingInput& input : state.pending) {
    PutU64(input.sequence, payload);
    PutField(input.problems, payload);
  }
  std::string out(kMagic);
  PutU32(state.version, out);
  PutU32(static_cast<uint32_t>(payload.size()), out);
  out += payload;
  out += CheckpointTag(out, key);
  return out;
}

absl::StatusOr<CheckpointState> DecodeCheckpointState(absl::string_view bytes,
                                                      absl::string_view key) {
  auto corrupt = [](absl::string_view what) {
    return absl::InvalidArgumentError(absl::StrCat("checkpoint: ", what));
  };
  if (bytes.substr(0, kMagic.size()) != kMagic) return corrupt("not a mocap-refine checkpoint");
  Reader reader(bytes.substr(kMagic.size()));
  CheckpointState state;
  uint32_t payload_size = 0;
  absl::string_view payload;
  absl::string_view tag;
  if (!reader.U32(state.version)) return corrupt("truncated or trailing bytes");
  if (state.version != kCheckpointFormatVersion) {
    return absl::InvalidArgumentError(absl::StrCat("checkpoint: format version ", state.version,
                                                   ", this server reads only ",
                                                   kCheckpointFormatVersion));
  }
  if (!reader.U32(payload_size) || !reader.Bytes(payload_size, payload) ||
      !reader.Bytes(kTagBytes, tag) || !reader.empty()) {
    return corrupt("truncated or trailing bytes");
  }
  const std::string expected = CheckpointTag(bytes.substr(0, bytes.size() - kTagBytes), key);
  if (expected.size() != kTagBytes || CRYPTO_memcmp(expected.data(), tag.data(), kTagBytes) != 0) {
    return corrupt(key.empty()
                       ? "checksum mismatch (or made by a server with a --checkpoint_key_file)"
                       : "authentication failed: altered, or not made with this server's "
                         "--checkpoint_key_file");
  }
  Reader fields(payload);
  uint64_t frames_pushed = 0;
  uint32_t flags = 0;
  uint64_t last_time = 0;
  uint32_t pending = 0;
  if (!fields.U64(state.last_sequence) || !fields.U64(frames_pushed) ||
      !fields.Field(state.skeleton) || !fields.Field(state.method_name) ||
      !fields.Field(state.refiner_state) || !fields.U32(flags) || flags > 3u ||
      !fields.U64(last_time) || !fields.Field(state.summary) || !fields.U32(pending) ||
      frames_pushed > static_cast<uint64_t>(INT64_MAX)) {
    return corrupt("malformed payload");
  }
  // Each pending input takes at least 12 bytes: a count above that is a lie.
  if (pending > payload.size() / 12) return corrupt("malformed payload");
  state.pending.resize(pending);
  for (PendingInput& input : state.pending) {
    if (!fields.U64(input.sequence) || !fields.Field(input.problems)) {
      return corrupt("malformed payload");
    }
  }
  if (!fields.empty()) return corrupt("malformed payload");
  state.has_last_sequence = (flags & 1u) != 0;
  state.has_last_capture_time = (flags & 2u) != 0;
  state.last_capture_time_us = static_cast<int64_t>(last_time);
  state.frames_pushed = static_cast<int64_t>(frames_pushed);
  return state;
}

}  // namespace mocap::server
