// Reader for the JSON that the Azure Kinect Body Tracking SDK's offline
// processor (k4abt_offline_processor) writes:
//
//   {"frames": [{"timestamp_usec": 366666, "bodies": [{"body_id": 1,
//       "joint_positions": [[x, y, z], ... 32], "confidence_level": [2, ... 32]}]}, ...],
//    "joint_names": ["PELVIS", "SPINE_NAVEL", ...], ...}
//
// The result uses the built-in "azure_kinect" skeleton (32 joints in k4abt
// order; a "joint_names" list, when present, must have 32 entries; the SDK's
// spelling of the names varies between versions, so the order is what counts). Positions
// are millimetres in the depth camera's frame (x right, y down, z forward);
// they become metres with y up and z towards the camera: (x, −y, −z)/1000, a
// rotation, so the skeleton keeps its handedness and the angles their signs.
// Confidence levels map to [0, 1]: NONE (0) → 0 (missing), LOW (1,
// predicted while occluded) → 0.5, MEDIUM (2) and HIGH (3) → 1.
//
// One body is read: AzureKinectJsonOptions::body_id, or the first body of
// the file (a warning names the other ids when there are several). A frame
// without that body keeps its time with every joint missing. Frames whose
// time does not increase are an error.
//
//   absl::StatusOr<motion::Recording> take = ReadAzureKinectJson("walk.json", {});
#ifndef MOCAP_CORE_IO_AZURE_KINECT_JSON_READER_H_
#define MOCAP_CORE_IO_AZURE_KINECT_JSON_READER_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/motion/motion.h"

namespace mocap::io {

struct AzureKinectJsonOptions {
  int body_id = -1;  // the body to read; -1: the first body of the file

  // INVALID_ARGUMENT unless body_id is -1 or >= 0.
  absl::Status Validate() const;
};

// NOT_FOUND for a missing file; INVALID_ARGUMENT "PATH:LINE: problem" for
// text that is not JSON, no "frames" array, a frame without timestamp_usec or
// bodies, a body whose joint_positions are not 32 triples of numbers or whose
// confidence_level is not 32 levels 0-3, joint_names not 32 long,
// times not increasing, a body_id no frame has, or no frames.
absl::StatusOr<motion::Recording> ReadAzureKinectJson(const std::string& path,
                                                      const AzureKinectJsonOptions& options = {});

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_AZURE_KINECT_JSON_READER_H_
