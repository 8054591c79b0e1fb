#include "core/optimise/bone_length_estimator_codec.h"

#include <cstdint>

namespace mocap::optimise {

void Encode(const BoneLengthEstimator::State& state, base::ByteWriter& out) {
  out.Dense(state.window_m);
  out.Count(state.count.size());
  for (int count : state.count) out.I32(count);
  out.Dense(state.lengths_m);
  out.Dense(state.sum_squared_m2);
  out.Count(state.sum_count.size());
  for (int64_t count : state.sum_count) out.I64(count);
  out.Dense(state.raw_moments);
}

bool Decode(base::ByteReader& in, BoneLengthEstimator::State& state) {
  in.Dense(state.window_m);
  if (!in.Count(state.count.size())) return false;
  for (int& count : state.count) count = in.Int(0, state.window_m.rows());
  in.Dense(state.lengths_m);
  in.Dense(state.sum_squared_m2);
  if (in.Count(state.sum_count.size())) {
    for (int64_t& count : state.sum_count) {
      count = in.I64();
      if (count < 0) in.Fail();
    }
  }
  in.Dense(state.raw_moments);
  return in.ok();
}

}  // namespace mocap::optimise
