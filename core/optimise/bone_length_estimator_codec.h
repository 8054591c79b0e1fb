// Encode / Decode of BoneLengthEstimator::State: the bytes a session
// checkpoint (core/pipeline/refiner_checkpoint.cc) holds for the bone-length
// estimator, in the byte codec of core/base/byte_codec.h.
//
// Layout: window_m (N × M, row by row), u32 M and the per-bone counts,
// lengths_m, sum_squared_m2, u32 M and the per-bone sum counts, raw_moments
// (3 × M). Decode reads into a state of the estimator's own shape (from
// ExportState() of an estimator made with the same skeleton and options):
// every count must equal that shape's, a bone's window count lie in [0, N]
// and its sum count be ≥ 0; otherwise the reader fails and the state is
// partly overwritten. ImportState checks the rest (the raw moments).
//
//   base::ByteWriter out;  Encode(estimator.ExportState(), out);
//   BoneLengthEstimator::State back = other.ExportState();  // same set-up
//   base::ByteReader in(out.bytes());
//   if (Decode(in, back) && in.empty()) status = other.ImportState(back);
#ifndef MOCAP_CORE_OPTIMISE_BONE_LENGTH_ESTIMATOR_CODEC_H_
#define MOCAP_CORE_OPTIMISE_BONE_LENGTH_ESTIMATOR_CODEC_H_

#include "core/base/byte_codec.h"
#include "core/optimise/bone_length_estimator.h"

namespace mocap::optimise {

void Encode(const BoneLengthEstimator::State& state, base::ByteWriter& out);
bool Decode(base::ByteReader& in, BoneLengthEstimator::State& state);

}  // namespace mocap::optimise

#endif  // MOCAP_CORE_OPTIMISE_BONE_LENGTH_ESTIMATOR_CODEC_H_
