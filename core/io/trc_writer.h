// Writer for OpenSim marker files (.trc, "Track Row Column", Motion Analysis
// Corp.): the joints of a recording as markers, in metres, for OpenSim's
// scaling and inverse kinematics.
//
//   PathFileType  4  (X/Y/Z)  walk.trc
//   DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame
//   OrigNumFrames 120.000000  120.000000  343  21  m  120.000000  1  343 Frame#  Time  Hips
//   LeftUpLeg ...
//               X1  Y1  Z1  X2  Y2  Z2 ...
//   (blank line)
//   1  0.000000  0.587911  0.942887  -1.698960 ...
//
// Tab-separated; the rates are the recording's nominal rate, Time the capture
// time of each frame, coordinates "%.6f" in the recording's own axes.
//
//   absl::Status written = WriteTrc("walk.trc", walk);
#ifndef MOCAP_CORE_IO_TRC_WRITER_H_
#define MOCAP_CORE_IO_TRC_WRITER_H_

#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "core/motion/motion.h"

namespace mocap::io {

// The TRC text; file_name goes into the PathFileType line.
std::string FormatTrc(const motion::Recording& recording, absl::string_view file_name);

// Writes FormatTrc(recording, file name of path), a megabyte at a time,
// replacing the file as WriteTextFile does; the operating system's error otherwise.
absl::Status WriteTrc(const std::string& path, const motion::Recording& recording);
// The same for frame_count frames of a skeleton at a nominal rate, handed
// over one at a time.
absl::Status WriteTrc(const std::string& path, const skeleton::Skeleton& skeleton,
                      double nominal_rate_hz, int frame_count, const motion::FrameSource& frame_at);

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_TRC_WRITER_H_
