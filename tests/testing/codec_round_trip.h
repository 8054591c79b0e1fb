// One round-trip check for every checkpoint codec.
//
// RoundTrips(value, shape, encode, decode) holds when
//   1. decode(encode(value)) succeeds (into a copy of shape, the empty state
//      of the same set-up that a decoder fills),
//   2. encoding what came back gives the same bytes (nothing lost, nothing
//      made up), and
//   3. every strict prefix of the bytes (0 … size − 1 of them) is refused,
//      and no prefix crashes (ASan/UBSan see every read in the sanitizer
//      stages).
// CodecRoundTrips(value, shape) is the same for a type with
// Encode(const T&, base::ByteWriter&) and bool Decode(base::ByteReader&, T&)
// (found by argument-dependent lookup), which must also consume every byte.
//
//   filters::BankState state = bank.InitialState();  /* Step some frames */
//   EXPECT_TRUE(testing::CodecRoundTrips(state, bank.InitialState()));
//   EXPECT_TRUE(testing::RoundTrips(state, CheckpointState{},
//                                   [](const auto& s) { return EncodeCheckpointState(s); },
//                                   [](absl::string_view b, CheckpointState& s) { ... }));
#ifndef MOCAP_TESTS_TESTING_CODEC_ROUND_TRIP_H_
#define MOCAP_TESTS_TESTING_CODEC_ROUND_TRIP_H_

#include <cstddef>
#include <string>
#include <utility>

#include "absl/strings/string_view.h"
#include "core/base/byte_codec.h"
#include "gtest/gtest.h"

namespace mocap::testing {

// encode: std::string(const T&); decode: bool(absl::string_view, T&).
template <typename T, typename EncodeFn, typename DecodeFn>
::testing::AssertionResult RoundTrips(const T& value, const T& shape, EncodeFn encode,
                                      DecodeFn decode) {
  const std::string bytes = encode(value);
  T back = shape;
  if (!decode(absl::string_view(bytes), back)) {
    return ::testing::AssertionFailure() << "its own " << bytes.size() << " bytes do not decode";
  }
  const std::string again = encode(back);
  if (again != bytes) {
    size_t at = 0;
    while (at < bytes.size() && at < again.size() && bytes[at] == again[at]) ++at;
    return ::testing::AssertionFailure() << "re-encoded bytes differ from byte " << at << " ("
                                         << bytes.size() << " then " << again.size() << " bytes)";
  }
  for (size_t size = 0; size < bytes.size(); ++size) {
    T partial = shape;
    if (decode(absl::string_view(bytes).substr(0, size), partial)) {
      return ::testing::AssertionFailure()
             << "the first " << size << " of " << bytes.size() << " bytes decode";
    }
  }
  return ::testing::AssertionSuccess() << bytes.size() << " bytes";
}

template <typename T>
::testing::AssertionResult CodecRoundTrips(const T& value, const T& shape) {
  return RoundTrips(
      value, shape,
      [](const T& v) {
        base::ByteWriter out;
        Encode(v, out);
        return std::move(out).Release();
      },
      [](absl::string_view bytes, T& v) {
        base::ByteReader in(bytes);
        return Decode(in, v) && in.empty();
      });
}

}  // namespace mocap::testing

#endif  // MOCAP_TESTS_TESTING_CODEC_ROUND_TRIP_H_
