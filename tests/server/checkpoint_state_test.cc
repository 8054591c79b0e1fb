#include "server/checkpoint_state.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::server {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

TEST(Crc32, MatchesTheStandardCheckValue) {
  // The CRC-32/ISO-HDLC check value of "123456789" (the catalogue value every
  // implementation, e.g. zlib's crc32, reproduces).
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(Crc32(""), 0u);
}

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
  EXPECT_EQ(bytes.substr(4, 4), std::string("\x03\0\0\0", 4));  // version 3, little-endian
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
  future[4] = 4;  // too new
  EXPECT_THAT(DecodeCheckpointState(future).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("version 4")));
  std::string old = bytes;
  old[4] = 2;  // version 2 had an unkeyed CRC-32
  EXPECT_THAT(DecodeCheckpointState(old).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("version 2")));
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

}  // namespace
}  // namespace mocap::server
