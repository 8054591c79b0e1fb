// Frames on the wire: proto Frame -> motion::Frame with validation, and
// pipeline::RefinedFrame -> proto RefinedFrame (and back, for clients).
//
// Validation of an incoming frame of a J-joint skeleton:
//   positions_m.size() != 3·J                  -> INVALID_ARGUMENT naming the sequence
//   confidence.size() not in {0, J}            -> INVALID_ARGUMENT naming the sequence
//   a coordinate NaN/±Inf                      -> joint missing (confidence 0,
//                                                 coordinates 0), counted
//   |coordinate| > limits.max_abs_coordinate_m -> joint missing, counted
//   confidence NaN or < 0 -> 0, > 1 -> 1       -> counted; confidence 0 = missing
// so the refiner never sees a non-finite number and a bad joint never ends
// the session. Positions travel as float: the server refines exactly the
// float values the client sent, widened to double.
//
//   absl::StatusOr<DecodedFrame> decoded = FrameFromProto(request.frame(), 21, {});
//   if (!decoded.ok()) return decoded.status();      // the stream ends with it
//   refiner.Push(request.frame().sequence(), decoded->frame, out);
#ifndef MOCAP_PROTO_WIRE_FRAME_CONVERSION_H_
#define MOCAP_PROTO_WIRE_FRAME_CONVERSION_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "core/motion/coordinate_limits.h"
#include "core/motion/motion.h"
#include "core/pipeline/refiner.h"
#include "mocap/refine/v1/refiner.pb.h"

namespace mocap::wire {

namespace v1 = ::mocap::refine::v1;

struct FrameLimits {
  // A coordinate farther than this from the origin is not a body joint of a
  // depth sensor's scene; metres.
  double max_abs_coordinate_m = motion::kMaxAbsCoordinateM;
};

struct DecodedFrame {
  motion::Frame frame;         // what the refiner gets
  v1::InputProblems problems;  // what was wrong with the values (all 0 for a clean frame)
  // Joints whose confidence is 0 after validation (the refiner predicts them only).
  int missing_joints = 0;
};

// INVALID_ARGUMENT (naming the sequence and the counts) when the shape is
// wrong; bad values are repaired and counted as the header says.
absl::StatusOr<DecodedFrame> FrameFromProto(const v1::Frame& frame, int joint_count,
                                            const FrameLimits& limits);
// The same into *out, reusing its storage (the server's per-session buffer:
// no allocation once it has held a frame of this skeleton). *out is
// unspecified after an error.
absl::Status FrameFromProto(const v1::Frame& frame, int joint_count, const FrameLimits& limits,
                            DecodedFrame* out);

// What a client sends for this frame (confidence omitted when all 1).
v1::Frame FrameToProto(uint64_t sequence, const motion::Frame& frame);
// The same into *out, reusing its repeated fields' storage (no allocation
// once out has held a frame of this size).
void FrameToProto(uint64_t sequence, const motion::Frame& frame, v1::Frame* out);

// Positions, sigmas, bone lengths, angles and the refiner's report; timing and
// input problems are the server's to fill.
void RefinedFrameToProto(const pipeline::RefinedFrame& refined, v1::RefinedFrame* out);

// The inverse for clients (floats widened to double).
pipeline::RefinedFrame RefinedFrameFromProto(const v1::RefinedFrame& refined);

}  // namespace mocap::wire

#endif  // MOCAP_PROTO_WIRE_FRAME_CONVERSION_H_
