#include "core/pipeline/frame_report_codec.h"

namespace mocap::pipeline {

void Encode(const FrameReport& report, base::ByteWriter& out) {
  out.I32(report.missing_joints);
  out.I32(report.coasting_joints);
  out.I32(report.censored_axes);
  out.I32(report.optimiser_generations);
  out.I32(report.optimiser_evaluations);
  out.F64(report.bone_error_m);
}

bool Decode(base::ByteReader& in, FrameReport& report) {
  report.missing_joints = in.I32();
  report.coasting_joints = in.I32();
  report.censored_axes = in.I32();
  report.optimiser_generations = in.I32();
  report.optimiser_evaluations = in.I32();
  report.bone_error_m = in.F64();
  return in.ok();
}

}  // namespace mocap::pipeline
