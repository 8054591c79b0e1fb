#include "server/checkpoint_state.h"

#include <string>
#include <utility>

#include "core/base/byte_codec.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "mocap/refine/server/checkpoint_state.pb.h"
#include "tests/testing/codec_round_trip.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::server {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

TEST(CheckpointState, RoundTripsEveryField) {
  CheckpointState state;
  state.last_sequence = 0xFFFFFFFF00000001ull;
  state.frames_pushed = 420;
  state.skeleton = "cmu21";
  state.method_name = "tkf+de_raw";
  state.refiner_state = std::string("\0\x01\xFFpayload", 10);
  state.has_last_sequence = true;
  state.has_last_capture_time = true;
  state.last_capture_time_us = -5;
  state.summary = "summary bytes";
  state.pending = {{7, "seven"}, {8, ""}};
  absl::StatusOr<CheckpointState> back = DecodeCheckpointState(EncodeCheckpointState(state));
  ASSERT_THAT(back.status(), IsOk());
  EXPECT_EQ(back->version, kCheckpointFormatVersion);
  EXPECT_EQ(back->last_sequence, state.last_sequence);
  EXPECT_EQ(back->frames_pushed, 420);
  EXPECT_EQ(back->skeleton, "cmu21");
  EXPECT_EQ(back->method_name, "tkf+de_raw");
  EXPECT_EQ(back->refiner_state, state.refiner_state);
  EXPECT_TRUE(back->has_last_sequence);
  EXPECT_TRUE(back->has_last_capture_time);
  EXPECT_EQ(back->last_capture_time_us, -5);
  EXPECT_EQ(back->summary, "summary bytes");
  ASSERT_EQ(back->pending.size(), 2u);
  EXPECT_EQ(back->pending[0].sequence, 7u);
  EXPECT_EQ(back->pending[0].problems, "seven");
  EXPECT_EQ(back->pending[1].sequence, 8u);
  EXPECT_EQ(back->pending[1].problems, "");
}

TEST(CheckpointState, EverySingleByteCorruptionIsRefused) {
  CheckpointState state;
  state.last_sequence = 12;
  state.skeleton = "lower6";
  state.method_name = "default";
  state.refiner_state = "refiner";
  state.pending = {{11, "x"}};
  const std::string bytes = EncodeCheckpointState(state);
  for (size_t i = 0; i < bytes.size(); ++i) {
    for (unsigned mask : {1u << (i % 8), 0xFFu}) {
      std::string corrupted = bytes;
      corrupted[i] = static_cast<char>(static_cast<unsigned char>(corrupted[i]) ^ mask);
      EXPECT_THAT(DecodeCheckpointState(corrupted).status(),
                  StatusIs(absl::StatusCode::kInvalidArgument, ::testing::_))
          << "byte " << i << " mask " << mask;
    }
  }
}

TEST(CheckpointState, StartsWithTheMagicAndVersion) {
  const std::string bytes = EncodeCheckpointState({});
  EXPECT_EQ(bytes.substr(0, 4), "MRCK");
  EXPECT_EQ(bytes.substr(4, 4), std::string("\x04\0\0\0", 4));  // version 4, little-endian
}

TEST(CheckpointState, RejectsCorruptedTruncatedAndForeignBytes) {
  CheckpointState state;
  state.skeleton = "lower6";
  const std::string bytes = EncodeCheckpointState(state);
  std::string flipped = bytes;
  flipped[14] = static_cast<char>(flipped[14] ^ 0x40);  // inside the payload
  EXPECT_THAT(DecodeCheckpointState(flipped).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("checksum")));
  EXPECT_THAT(DecodeCheckpointState(bytes.substr(0, bytes.size() - 1)).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("truncated")));
  EXPECT_THAT(DecodeCheckpointState(bytes + "x").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("trailing")));
  EXPECT_THAT(DecodeCheckpointState("not a checkpoint").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("not a mocap-refine")));
  std::string future = bytes;
  future[4] = 5;  // too new
  EXPECT_THAT(DecodeCheckpointState(future).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("version 5")));
  std::string old = bytes;
  old[4] = 2;  // version 2 had an unkeyed CRC-32
  EXPECT_THAT(DecodeCheckpointState(old).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("version 2")));
  old[4] = 3;  // version 3 laid the fields out by hand
  EXPECT_THAT(DecodeCheckpointState(old).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("version 3")));
}

// With a key, a checkpoint verifies only under that key: an unkeyed one, one
// of another key, and one whose payload was altered and resealed without the
// key (what a client can do) are all refused.
TEST(CheckpointState, AKeyedCheckpointVerifiesOnlyUnderItsKey) {
  CheckpointState state;
  state.skeleton = "lower6";
  state.last_sequence = 42;
  const std::string key(32, 'k');
  const std::string keyed = EncodeCheckpointState(state, key);
  absl::StatusOr<CheckpointState> back = DecodeCheckpointState(keyed, key);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->last_sequence, 42u);
  EXPECT_THAT(DecodeCheckpointState(keyed).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("checksum")));
  EXPECT_THAT(DecodeCheckpointState(keyed, std::string(32, 'x')).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("authentication failed")));
  state.last_sequence = 43;
  EXPECT_THAT(DecodeCheckpointState(EncodeCheckpointState(state), key).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("--checkpoint_key_file")));
  // Every single-byte change of the keyed bytes is refused under the key.
  for (size_t at = 0; at < keyed.size(); ++at) {
    std::string changed = keyed;
    changed[at] = static_cast<char>(changed[at] ^ 0x01);
    EXPECT_FALSE(DecodeCheckpointState(changed, key).ok()) << "byte " << at;
  }
}

// The helper every checkpoint codec is checked with: decoded, the state
// encodes to the same bytes, and no prefix of them decodes, with and without
// a key (a lag-window session's fields, pending inputs included).
TEST(CheckpointState, RoundTripsThroughTheCodecHelper) {
  CheckpointState state;
  state.last_sequence = 41;
  state.frames_pushed = 41;
  state.skeleton = "lower6";
  state.method_name = "default";
  state.refiner_state = std::string("MRRS\0\x02", 6);
  state.has_last_sequence = true;
  state.has_last_capture_time = true;
  state.last_capture_time_us = 1366653;
  state.summary = "summary";
  state.pending = {{40, "p40"}, {41, ""}};
  for (const std::string& key : {std::string(), std::string(32, 'k')}) {
    EXPECT_TRUE(::mocap::testing::RoundTrips(
        state, CheckpointState{},
        [&](const CheckpointState& s) { return EncodeCheckpointState(s, key); },
        [&](absl::string_view bytes, CheckpointState& s) {
          absl::StatusOr<CheckpointState> back = DecodeCheckpointState(bytes, key);
          if (!back.ok()) return false;
          s = *std::move(back);
          return true;
        }))
        << (key.empty() ? "unkeyed" : "keyed");
  }
}

// "MRCK" | version 4 | u32 length | message | SHA-256: an envelope around any
// message bytes, with a valid (unkeyed) tag.
std::string Sealed(const std::string& message) {
  base::ByteWriter out;
  out.Raw("MRCK");
  out.U32(kCheckpointFormatVersion);
  out.Count(message.size());
  out.Raw(message);
  std::string bytes = std::move(out).Release();
  return bytes + CheckpointTag(bytes, "");
}

TEST(CheckpointState, TheFieldsAreTheServerCheckpointMessage) {
  CheckpointState state;
  state.last_sequence = 7;
  state.skeleton = "cmu21";
  state.pending = {{7, "x"}};
  const std::string bytes = EncodeCheckpointState(state);
  // After "MRCK", the version and the message length (12 bytes), before the tag.
  ::mocap::refine::server::CheckpointState message;
  ASSERT_TRUE(message.ParseFromString(bytes.substr(12, bytes.size() - 12 - 32)));
  EXPECT_EQ(message.last_sequence(), 7u);
  EXPECT_EQ(message.skeleton(), "cmu21");
  ASSERT_EQ(message.pending_size(), 1);
  EXPECT_EQ(message.pending(0).problems(), "x");
  EXPECT_EQ(Sealed(message.SerializeAsString()), bytes);
}

// Under a valid tag (what a server with a leaked key, or any client of an
// unkeyed server, can make), a message that does not parse, carries a field
// this version does not know, or counts frames below 0 is refused.
TEST(CheckpointState, AMalformedMessageUnderAValidTagIsRefused) {
  ::mocap::refine::server::CheckpointState message;
  message.set_skeleton("lower6");
  ASSERT_THAT(DecodeCheckpointState(Sealed(message.SerializeAsString())).status(), IsOk());
  const std::string malformed = "malformed payload";
  // A length-delimited field 3 whose length runs past the end.
  EXPECT_THAT(DecodeCheckpointState(Sealed("\x1a\x7f")).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(malformed)));
  // Field 99 (varint 1): tag (99 << 3) | 0 = 792 = 0x98 0x06.
  EXPECT_THAT(DecodeCheckpointState(Sealed(message.SerializeAsString() + "\x98\x06\x01")).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(malformed)));
  ::mocap::refine::server::CheckpointState unknown_in_pending = message;
  unknown_in_pending.add_pending()->set_sequence(1);
  std::string pending_bytes = unknown_in_pending.SerializeAsString();
  // The pending entry is the last field: 0x52 (field 10, length-delimited),
  // its length, then its body; one more varint field 9 inside it.
  ASSERT_EQ(pending_bytes[pending_bytes.size() - 4], '\x52');
  pending_bytes[pending_bytes.size() - 3] = 4;
  pending_bytes += "\x48\x01";
  EXPECT_THAT(DecodeCheckpointState(Sealed(pending_bytes)).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(malformed)));
  ::mocap::refine::server::CheckpointState negative = message;
  negative.set_frames_pushed(-1);
  EXPECT_THAT(DecodeCheckpointState(Sealed(negative.SerializeAsString())).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(malformed)));
}

}  // namespace
}  // namespace mocap::server
