// ByteWriter and ByteReader: the one little-endian byte codec of checkpoints.
//
// Every state type that a checkpoint carries has an Encode(state, writer) and
// a Decode(reader, state) beside it (core/filters/filter_state_codec.h,
// core/optimise/bone_length_estimator_codec.h, ...); this file is what they
// are written in. Integers are little-endian, a double is its IEEE-754 bits
// as a u64, a bool one byte 0 or 1, a string a u32 length and its bytes, an
// Eigen matrix a u32 element count and its elements row by row.
//
// The reader trusts nothing and never throws or crashes: the first read that
// fails (past the end, a bool byte other than 0/1, an int out of its range, a
// count other than the expected one) makes ok() false for good, and every
// later read returns zero without consuming anything. A decoder reads
// everything and checks ok() (and empty()) once at the end.
//
//   base::ByteWriter out;  out.U32(7);  out.F64(0.5);  out.String("lower6");
//   base::ByteReader in(out.bytes());
//   in.U32();  in.F64();  in.String();  // 7, 0.5, "lower6"; in.ok() && in.empty()
#ifndef MOCAP_CORE_BASE_BYTE_CODEC_H_
#define MOCAP_CORE_BASE_BYTE_CODEC_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>

#include "Eigen/Core"
#include "absl/strings/string_view.h"

namespace mocap::base {

// Appends to a string. Copyable value type.
class ByteWriter {
 public:
  void U8(uint8_t value) { bytes_.push_back(static_cast<char>(value)); }
  void Bool(bool value) { U8(value ? 1 : 0); }
  void U32(uint32_t value);
  void U64(uint64_t value);
  void I32(int32_t value) { U32(static_cast<uint32_t>(value)); }
  void I64(int64_t value) { U64(static_cast<uint64_t>(value)); }
  void F64(double value);
  // A count of what follows (u32).
  void Count(size_t count) { U32(static_cast<uint32_t>(count)); }
  // u32 length, then the bytes.
  void String(absl::string_view value);
  // The bytes as they are, no length.
  void Raw(absl::string_view value) { bytes_.append(value.data(), value.size()); }
  // u32 element count, then the elements row by row.
  template <typename Derived>
  void Dense(const Eigen::DenseBase<Derived>& m) {
    Count(static_cast<size_t>(m.size()));
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) F64(m(r, c));
    }
  }

  const std::string& bytes() const { return bytes_; }
  std::string Release() && { return std::move(bytes_); }

 private:
  std::string bytes_;
};

// Reads from the front of a view (which must outlive the reader); the first
// failure sticks. Copyable value type.
class ByteReader {
 public:
  explicit ByteReader(absl::string_view bytes) : bytes_(bytes) {}
  // The reader views the bytes: a temporary string would be gone before the
  // first read.
  explicit ByteReader(std::string&&) = delete;

  bool ok() const { return ok_; }
  bool empty() const { return bytes_.empty(); }
  size_t remaining() const { return bytes_.size(); }
  // Marks the input malformed (a decoder's own check failed).
  void Fail() { ok_ = false; }

  uint8_t U8() { return static_cast<uint8_t>(Unsigned(1)); }
  bool Bool();  // fails on a byte other than 0 or 1
  uint32_t U32() { return static_cast<uint32_t>(Unsigned(4)); }
  uint64_t U64() { return Unsigned(8); }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  int64_t I64() { return static_cast<int64_t>(U64()); }
  double F64();
  // An i32 in [lower, upper]; 0 on failure.
  int Int(int64_t lower, int64_t upper);
  // A u32 count that must equal expected; returns ok().
  bool Count(size_t expected);
  // A u32 length and that many bytes (no more than remain).
  std::string String();
  // The next size bytes as they are; empty on failure.
  absl::string_view Raw(size_t size);
  // A u32 count that must equal m.size(), then the elements row by row into
  // m (whose shape the caller has set).
  template <typename Derived>
  void Dense(Eigen::DenseBase<Derived>& m) {
    if (!Count(static_cast<size_t>(m.size()))) return;
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) m(r, c) = F64();
    }
  }
  template <typename Derived>
  void Dense(Eigen::DenseBase<Derived>&& m) {
    Dense(m);
  }

 private:
  uint64_t Unsigned(int width);

  absl::string_view bytes_;
  bool ok_ = true;
};

}  // namespace mocap::base

#endif  // MOCAP_CORE_BASE_BYTE_CODEC_H_
