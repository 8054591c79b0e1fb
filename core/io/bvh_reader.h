// Reader for Biovision Hierarchy (BVH) motion files: the HIERARCHY of joints
// with their OFFSETs and CHANNELS, and the MOTION table of channel values,
// turned into joint positions in metres by forward kinematics.
//
// Joint j has an offset o_j from its parent (file units) and channels: any of
// Xposition Yposition Zposition (a translation t_j) and Xrotation Yrotation
// Zrotation in any order. Rotation channels compose in the order listed,
// intrinsically: channels "Zrotation Xrotation Yrotation" give
//
//   (B1) L_j = Rz(z) · Rx(x) · Ry(y)
//   (B2) R_j = R_parent(j) · L_j                       (root: R_parent = I)
//   (B3) p_j = p_parent(j) + R_parent(j) · s · (o_j + t_j)   (root: p_parent = 0)
//
// with s = BvhOptions::scale_to_m. An "End Site" is a joint without channels,
// named "<parent>_End".
//
//   absl::StatusOr<BvhFile> bvh = ReadBvhFile("02_01.bvh");
//   motion::Positions p = BvhForwardKinematics(*bvh, /*frame=*/1, kCmuUnitToM);
//   absl::StatusOr<motion::Recording> walk = ReadBvh("02_01.bvh", {});  // cmu21
#ifndef MOCAP_CORE_IO_BVH_READER_H_
#define MOCAP_CORE_IO_BVH_READER_H_

#include <string>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/io/skeleton_choice.h"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"

namespace mocap::io {

// Metres per CMU unit (CMU FAQ: inches / 0.45), the unit of the CMU ASF, AMC
// and BVH files: 0.0254 / 0.45 = 0.056444.
inline constexpr double kCmuUnitToM = 0.0254 / 0.45;

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

struct BvhJoint {
  std::string name;                                  // as in the file; End Sites "<parent>_End"
  int parent = skeleton::kNoParent;                  // index into BvhFile::joints
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // o_j, file units
  std::vector<BvhChannel> channels;                  // in file order
  int first_channel = 0;                             // column of its first channel in a frame
  bool end_site = false;
};

// A parsed BVH file, values as written (rotations in degrees, file units).
struct BvhFile {
  std::string path;
  std::vector<BvhJoint> joints;  // file order: every parent before its children
  int channel_count = 0;         // values per frame
  double frame_time_s = 0.0;     // `Frame Time:`
  Eigen::MatrixXd values;        // channel_count × frames, `MOTION` rows as columns
  // A file that ends inside its motion table after k ≥ 1 complete frames
  // keeps those k ("PATH:LINE: the file ends inside frame k ..." here).
  std::vector<std::string> warnings;

  int frame_count() const { return static_cast<int>(values.cols()); }
  // Index of the joint with this name, or kNoJoint.
  int FindJoint(absl::string_view joint_name) const;
};

struct BvhOptions {
  // Metres per file unit. The CMU conversions use the ASF unit, 0.056444
  // (kCmuUnitToM); files in centimetres need 0.01, in metres 1.0.
  double scale_to_m = kCmuUnitToM;
  SkeletonChoice skeleton = SkeletonChoice::kCmu21;  // cmu21, or every BVH joint and End Site
  int skip_frames = 0;  // frames dropped at the start (the CMU BVH files open with a T-pose: 1)
  int decimation = 1;   // keep every n-th of the remaining frames

  // INVALID_ARGUMENT unless scale_to_m is finite and > 0, skip_frames ≥ 0, decimation ≥ 1.
  absl::Status Validate() const;
};

// Reads a BVH file. NOT_FOUND for a missing file; INVALID_ARGUMENT
// "PATH:LINE: problem" for a malformed one (unknown keyword or channel, wrong
// channel or value count, non-number, fewer or more frames than `Frames:`,
// more than one ROOT, empty file).
absl::StatusOr<BvhFile> ReadBvhFile(const std::string& path);

// Forward kinematics (B1)-(B3) of one frame, one column per BvhFile joint, metres.
motion::Positions BvhForwardKinematics(const BvhFile& bvh, int frame, double scale_to_m);

// The skeleton of every BVH joint (End Sites included), joint j = BvhFile joint j.
absl::StatusOr<skeleton::Skeleton> BvhFullSkeleton(const BvhFile& bvh);

// Per cmu21 joint, the BvhFile joint it is. Knows the CMU MotionBuilder names
// (Hips, LeftUpLeg, LeftLeg, ... the cmu21 names themselves: the BVH joint
// LeftUpLeg sits at the end of the ASF bone lhipjoint) and the 3dsMax names
// (LeftHip, LeftKnee, LeftAnkle, LeftToe, Chest, Chest2, Neck, Head,
// LeftShoulder, LeftElbow, LeftWrist, LFingers, ...). INVALID_ARGUMENT naming
// the joints missing from both sets otherwise.
absl::StatusOr<std::vector<int>> BvhCmu21Joints(const BvhFile& bvh);

// BVH -> a Recording in metres: kept frame k at round(k · frame_time) µs after
// the first kept frame, confidences 1, nominal rate 1 / (frame_time ·
// decimation), source the path.
absl::StatusOr<motion::Recording> ReadBvh(const std::string& path, const BvhOptions& options = {});

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_BVH_READER_H_
