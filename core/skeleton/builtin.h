// The skeletons mocap-refine knows by name, and the joint maps between them.
//
//   cmu21        the 21 distinct joints of the CMU skeleton (Holden et al.), as
//                the paper evaluates on; root Hips.
//   lower6       the OSU set of the paper: LeftHip, LeftKnee, LeftAnkle,
//                RightHip, RightKnee, RightAnkle; root LeftHip, so the bones
//                are the pelvis width, the thighs and the shanks.
//   kinect_v2    Microsoft Kinect v2 SDK, 25 joints in JointType order.
//   azure_kinect Azure Kinect Body Tracking SDK, 32 joints in k4abt order.
//
//   absl::StatusOr<Skeleton> cmu = BuiltIn("cmu21");
//   absl::StatusOr<JointMap> map = BuiltInMap("kinect_v2", "lower6");
//   // map->source_joint[target joint] = kinect_v2 index
#ifndef MOCAP_CORE_SKELETON_BUILTIN_H_
#define MOCAP_CORE_SKELETON_BUILTIN_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/skeleton/skeleton.h"

namespace mocap::skeleton {

// The built-in skeleton with this name; NOT_FOUND listing the known names.
absl::StatusOr<Skeleton> BuiltIn(absl::string_view name);

// Names accepted by BuiltIn, in a fixed order.
std::vector<std::string> BuiltInNames();

// Which source joint stands for each target joint where two joint sets
// overlap. Joints with no counterpart map to kNoJoint.
struct JointMap {
  std::string source;             // source skeleton name
  std::string target;             // target skeleton name
  std::vector<int> source_joint;  // per target joint: source index or kNoJoint
};

// Maps between built-in skeletons: kinect_v2, azure_kinect and cmu21 to
// lower6, kinect_v2 and azure_kinect to cmu21. NOT_FOUND for other pairs.
absl::StatusOr<JointMap> BuiltInMap(absl::string_view source, absl::string_view target);

// Builds a map from (target name, source name) pairs; INVALID_ARGUMENT when a
// name is not in its skeleton.
absl::StatusOr<JointMap> MakeJointMap(
    const Skeleton& source, const Skeleton& target,
    const std::vector<std::pair<std::string, std::string>>& target_to_source);

}  // namespace mocap::skeleton

#endif  // MOCAP_CORE_SKELETON_BUILTIN_H_
