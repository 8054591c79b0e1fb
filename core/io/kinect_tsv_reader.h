// Reader for the Kinect v2 recordings exported by the Krajjat toolbox
// (tab-separated; ../shared/data/kinect/): "key<TAB>value" metadata lines,
// then a header "Timestamp<TAB>Head_X<TAB>Head_Y<TAB>Head_Z<TAB>..." and one
// row per frame, time in seconds and positions in metres.
//
// The file carries 21 of the 25 Kinect v2 joints; the result uses the
// built-in "kinect_v2" skeleton. A joint the file lacks (HandTipLeft,
// ThumbLeft, HandTipRight, ThumbRight) gets confidence 0 and the position of
// its nearest ancestor that the file has (HandTipLeft at HandLeft, ThumbLeft
// at WristLeft), never NaN. Capture times are the file's own (irregular:
// jitter and dropped frames), rounded to the microsecond; the nominal rate
// is 1 / median Δt. A last row cut short (fewer fields, nothing after it) is
// dropped with a warning in Recording::warnings.
//
//   absl::StatusOr<motion::Recording> take = ReadKinectTsv("kinect_v2_krajjat_sequence.tsv");
//   take->frame_count();      // 1100
//   take->nominal_rate_hz;    // about 1 / 0.060 s
#ifndef MOCAP_CORE_IO_KINECT_TSV_READER_H_
#define MOCAP_CORE_IO_KINECT_TSV_READER_H_

#include <string>

#include "absl/status/statusor.h"
#include "core/motion/motion.h"

namespace mocap::io {

// NOT_FOUND for a missing file; INVALID_ARGUMENT "PATH:LINE: problem" for an
// empty file, no Timestamp header, a column not <Joint>_X/_Y/_Z, an unknown
// joint (named), a joint without all three coordinates, a row with the wrong
// field count, a non-number or nan/inf, times not increasing, or no rows.
absl::StatusOr<motion::Recording> ReadKinectTsv(const std::string& path);

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_KINECT_TSV_READER_H_
