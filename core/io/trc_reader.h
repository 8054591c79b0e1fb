// Reader for OpenSim marker files (.trc, PathFileType 4), as OpenSim,
// Pose2Sim and WriteTrc write them:
//
//   PathFileType  4  (X/Y/Z)  walk.trc
//   DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  ...
//   30.00     30.00       343        21          mm     30.00         ...
//   Frame#  Time  Hips        LeftUpLeg    ...
//                 X1  Y1  Z1  X2  Y2  Z2   ...
//
//   1       0.000000  587.9  942.9  -1699.0 ...
//
// Tab-separated. Units come from the header (m, cm, mm; TrcReadOptions can
// override them); DataRate is the nominal rate. Each marker becomes the
// skeleton joint of the same name (exactly, or ignoring case), or the joint a
// ColumnMap names for it; markers that match no joint are ignored (one
// warning), joints without a marker are missing in every frame. The skeleton
// is TrcReadOptions::skeleton, or the built-in that matches most markers
// (fewest joints on a tie). An empty or `nan` cell makes that joint missing
// in that frame (confidence 0, position NaN); a cut-off last row is dropped
// with a warning.
//
//   absl::StatusOr<motion::Recording> take = ReadTrc("refined.trc");
#ifndef MOCAP_CORE_IO_TRC_READER_H_
#define MOCAP_CORE_IO_TRC_READER_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/io/column_map.h"
#include "core/motion/motion.h"

namespace mocap::io {

struct TrcReadOptions {
  std::string skeleton;  // built-in name; empty: inferred from the marker names
  std::string units;     // "m", "cm", "mm"; empty: the header's
  ColumnMap joint_map;   // marker name -> joint

  // INVALID_ARGUMENT for an unknown skeleton or units.
  absl::Status Validate() const;
};

// NOT_FOUND for a missing file; INVALID_ARGUMENT "PATH:LINE: problem" for a
// file without the PathFileType / header lines, a header without Units or
// NumMarkers, unknown units, no marker matching a joint, a row with the wrong
// field count, a non-number, times not increasing, or no rows.
absl::StatusOr<motion::Recording> ReadTrc(const std::string& path,
                                          const TrcReadOptions& options = {});

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_TRC_READER_H_
