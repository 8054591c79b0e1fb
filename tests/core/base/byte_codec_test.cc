// ByteWriter / ByteReader: the byte layout the checkpoint format documents
// (little-endian integers, IEEE-754 doubles, u32-counted strings and
// matrices), and a reader whose first failure sticks.
#include "core/base/byte_codec.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>

#include "Eigen/Core"
#include "gtest/gtest.h"
#include "tests/testing/codec_round_trip.h"

namespace mocap::base {
namespace {

TEST(ByteWriter, WritesLittleEndianIntegersAndIeeeDoubles) {
  ByteWriter out;
  out.U32(0x01020304u);
  out.I32(-2);
  out.U64(0x0102030405060708ull);
  out.Bool(true);
  out.F64(1.0);  // IEEE-754 binary64 of 1.0 is 0x3FF0000000000000
  const std::string expected(
      "\x04\x03\x02\x01"
      "\xFE\xFF\xFF\xFF"
      "\x08\x07\x06\x05\x04\x03\x02\x01"
      "\x01"
      "\x00\x00\x00\x00\x00\x00\xF0\x3F",
      4 + 4 + 8 + 1 + 8);
  EXPECT_EQ(out.bytes(), expected);
}

TEST(ByteWriter, CountsStringsAndMatricesAndWritesMatricesRowByRow) {
  ByteWriter out;
  out.String("ab");
  Eigen::Matrix2d m;
  m << 1.0, 2.0, 3.0, 4.0;
  out.Dense(m);
  ByteReader in(out.bytes());
  EXPECT_EQ(in.U32(), 2u);
  EXPECT_EQ(std::string(in.Raw(2)), "ab");
  EXPECT_EQ(in.U32(), 4u);  // the element count
  // Row by row: m(0, 1) = 2 comes second (Eigen's storage is column-major).
  EXPECT_EQ(in.F64(), 1.0);
  EXPECT_EQ(in.F64(), 2.0);
  EXPECT_EQ(in.F64(), 3.0);
  EXPECT_EQ(in.F64(), 4.0);
  EXPECT_TRUE(in.ok());
  EXPECT_TRUE(in.empty());
}

TEST(ByteReader, ReadsBackWhatTheWriterWrote) {
  ByteWriter out;
  out.U8(200);
  out.I64(std::numeric_limits<int64_t>::min());
  out.F64(-0.0);
  out.F64(std::numeric_limits<double>::quiet_NaN());
  out.String(std::string("\0x", 2));
  out.Dense(Eigen::Vector3d(1.5, -2.5, 1e300));
  ByteReader in(out.bytes());
  EXPECT_EQ(in.U8(), 200);
  EXPECT_EQ(in.I64(), std::numeric_limits<int64_t>::min());
  const double negative_zero = in.F64();
  EXPECT_EQ(negative_zero, 0.0);
  EXPECT_TRUE(std::signbit(negative_zero));
  EXPECT_TRUE(std::isnan(in.F64()));
  EXPECT_EQ(in.String(), std::string("\0x", 2));
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  in.Dense(v);
  EXPECT_EQ(v, Eigen::Vector3d(1.5, -2.5, 1e300));
  EXPECT_TRUE(in.ok());
  EXPECT_TRUE(in.empty());
}

TEST(ByteReader, TheFirstFailureSticks) {
  ByteWriter out;
  out.U32(7);
  out.U32(8);
  ByteReader in(out.bytes());
  EXPECT_EQ(in.U64(), 0x0000000800000007ull);
  EXPECT_TRUE(in.ok());
  EXPECT_EQ(in.U8(), 0);  // past the end
  EXPECT_FALSE(in.ok());

  ByteReader failed(out.bytes());
  failed.Fail();
  EXPECT_EQ(failed.U32(), 0u);  // nothing is read once failed
  EXPECT_EQ(failed.remaining(), 8u);
  EXPECT_FALSE(failed.ok());
}

TEST(ByteReader, RefusesBadBoolsIntsCountsAndLengths) {
  {
    const std::string two("\x02", 1);  // the reader views its bytes: they must outlive it
    ByteReader in(two);
    EXPECT_FALSE(in.Bool());  // only 0 and 1 are bools
    EXPECT_FALSE(in.ok());
  }
  ByteWriter five;
  five.I32(5);
  {
    ByteReader in(five.bytes());
    EXPECT_EQ(in.Int(0, 4), 0);  // 5 is outside [0, 4]
    EXPECT_FALSE(in.ok());
  }
  {
    ByteReader in(five.bytes());
    EXPECT_EQ(in.Int(5, 5), 5);
    EXPECT_TRUE(in.ok());
  }
  {
    ByteReader in(five.bytes());
    EXPECT_FALSE(in.Count(4));  // a count of 5 where 4 are expected
  }
  {
    // A 3×1 vector's bytes into a 2×1 vector: the count differs.
    ByteWriter out;
    out.Dense(Eigen::Vector3d::Ones());
    ByteReader in(out.bytes());
    Eigen::Vector2d v = Eigen::Vector2d::Zero();
    in.Dense(v);
    EXPECT_FALSE(in.ok());
    EXPECT_EQ(v, Eigen::Vector2d::Zero());
  }
  {
    // A string length of 2³² − 1 with 1 byte behind it.
    const std::string huge("\xFF\xFF\xFF\xFFx", 5);
    ByteReader in(huge);
    EXPECT_EQ(in.String(), "");
    EXPECT_FALSE(in.ok());
  }
}

// A type of two fields, to check the round-trip helper itself: a codec that
// drops a field, or one that accepts a prefix, is caught.
struct Pair {
  int32_t a = 0;
  double b = 0.0;
};
void Encode(const Pair& pair, ByteWriter& out) {
  out.I32(pair.a);
  out.F64(pair.b);
}
bool Decode(ByteReader& in, Pair& pair) {
  pair.a = in.I32();
  pair.b = in.F64();
  return in.ok();
}

TEST(CodecRoundTrip, HoldsForAFaithfulCodecAndCatchesALossyOrLenientOne) {
  EXPECT_TRUE(testing::CodecRoundTrips(Pair{-3, 0.25}, Pair{}));
  auto encode = [](const Pair& pair) {
    ByteWriter out;
    Encode(pair, out);
    return std::move(out).Release();
  };
  auto drops_b = [](absl::string_view bytes, Pair& pair) {
    ByteReader in(bytes);
    pair.a = in.I32();
    (void)in.F64();
    return in.ok() && in.empty();
  };
  EXPECT_FALSE(testing::RoundTrips(Pair{-3, 0.25}, Pair{}, encode, drops_b));
  auto accepts_a_prefix = [](absl::string_view bytes, Pair& pair) {
    ByteReader in(bytes);
    pair.a = in.I32();
    if (in.remaining() >= 8) pair.b = in.F64();
    return in.ok();
  };
  EXPECT_FALSE(testing::RoundTrips(Pair{-3, 0.25}, Pair{}, encode, accepts_a_prefix));
}

}  // namespace
}  // namespace mocap::base
