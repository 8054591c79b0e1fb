#include "core/base/byte_codec.h"

#include <cstring>

namespace mocap::base {

void ByteWriter::U32(uint32_t value) {
  for (int i = 0; i < 4; ++i) U8(static_cast<uint8_t>(value >> (8 * i)));
}

void ByteWriter::U64(uint64_t value) {
  for (int i = 0; i < 8; ++i) U8(static_cast<uint8_t>(value >> (8 * i)));
}

void ByteWriter::F64(double value) {
  uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  U64(bits);
}

void ByteWriter::String(absl::string_view value) {
  Count(value.size());
  Raw(value);
}

uint64_t ByteReader::Unsigned(int width) {
  if (!ok_ || bytes_.size() < static_cast<size_t>(width)) {
    ok_ = false;
    return 0;
  }
  uint64_t value = 0;
  for (int i = 0; i < width; ++i) {
    value |= static_cast<uint64_t>(static_cast<unsigned char>(bytes_[i])) << (8 * i);
  }
  bytes_.remove_prefix(width);
  return value;
}

bool ByteReader::Bool() {
  const uint64_t value = Unsigned(1);
  if (value > 1) ok_ = false;
  return ok_ && value == 1;
}

double ByteReader::F64() {
  const uint64_t bits = U64();
  double value = 0.0;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

int ByteReader::Int(int64_t lower, int64_t upper) {
  const int32_t value = I32();
  if (value < lower || value > upper) ok_ = false;
  return ok_ ? value : 0;
}

bool ByteReader::Count(size_t expected) {
  if (U32() != expected) ok_ = false;
  return ok_;
}

std::string ByteReader::String() {
  const uint32_t size = U32();
  return std::string(Raw(size));
}

absl::string_view ByteReader::Raw(size_t size) {
  if (!ok_ || bytes_.size() < size) {
    ok_ = false;
    return {};
  }
  const absl::string_view value = bytes_.substr(0, size);
  bytes_.remove_prefix(size);
  return value;
}

}  // namespace mocap::base
