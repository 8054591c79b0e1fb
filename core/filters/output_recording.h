// OutputRecording: the empty result of a whole-recording peer filter (One Euro,
// zero-phase Butterworth), checked against its input.
//
// Every input frame must have J = skeleton.joint_count() position columns and
// either no confidences or J of them; the result has one frame per input frame
// with the same capture time, every position NaN and every confidence 0, for
// the filter to fill in. The source gets " | <stage>" appended.
//
//   absl::StatusOr<motion::Recording> out = OutputRecording(take, "one_euro");
//   if (!out.ok()) return out.status();  // names the first frame of the wrong size
#ifndef MOCAP_CORE_FILTERS_OUTPUT_RECORDING_H_
#define MOCAP_CORE_FILTERS_OUTPUT_RECORDING_H_

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/motion/motion.h"

namespace mocap::filters {

// INVALID_ARGUMENT naming the capture time of the first frame of the wrong size.
absl::StatusOr<motion::Recording> OutputRecording(const motion::Recording& input,
                                                  absl::string_view stage);

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_OUTPUT_RECORDING_H_
