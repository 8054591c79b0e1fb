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
  absl::StatusOr<CheckpointState> back = DecodeCheckpointState(EncodeCheckpointState(state));
  ASSERT_THAT(back.status(), IsOk());
  EXPECT_EQ(back->version, kCheckpointFormatVersion);
  EXPECT_EQ(back->last_sequence, state.last_sequence);
  EXPECT_EQ(back->frames_pushed, 420);
  EXPECT_EQ(back->skeleton, "cmu21");
  EXPECT_EQ(back->method_name, "tkf+de_raw");
  EXPECT_EQ(back->refiner_state, state.refiner_state);
}

TEST(CheckpointState, StartsWithTheMagicAndVersion) {
  const std::string bytes = EncodeCheckpointState({});
  EXPECT_EQ(bytes.substr(0, 4), "MRCK");
  EXPECT_EQ(bytes.substr(4, 4), std::string("\x01\0\0\0", 4));  // version 1, little-endian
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
  future[4] = 2;
  EXPECT_THAT(DecodeCheckpointState(future).status(),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("version 2")));
}

}  // namespace
}  // namespace mocap::server
