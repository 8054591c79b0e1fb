// Encode / Decode of FrameReport: the bytes a session checkpoint
// (refiner_checkpoint.cc) holds for each report the lag ring keeps back, in
// the byte codec of core/base/byte_codec.h.
//
// Layout: missing_joints, coasting_joints, censored_axes,
// optimiser_generations, optimiser_evaluations (i32 each), bone_error_m
// (f64). The counts are passed through to the caller's result as they are, so
// Decode accepts any values; it fails only on truncated bytes.
//
//   base::ByteWriter out;  Encode(report, out);
//   base::ByteReader in(out.bytes());  FrameReport back;  Decode(in, back);
#ifndef MOCAP_CORE_PIPELINE_FRAME_REPORT_CODEC_H_
#define MOCAP_CORE_PIPELINE_FRAME_REPORT_CODEC_H_

#include "core/base/byte_codec.h"
#include "core/pipeline/refiner.h"

namespace mocap::pipeline {

void Encode(const FrameReport& report, base::ByteWriter& out);
bool Decode(base::ByteReader& in, FrameReport& report);

}  // namespace mocap::pipeline

#endif  // MOCAP_CORE_PIPELINE_FRAME_REPORT_CODEC_H_
