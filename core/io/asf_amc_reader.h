// Reader for the Acclaim skeleton (ASF) and motion (AMC) files of the CMU
// Graphics Lab Motion Capture Database, with the forward kinematics that turns
// joint angles into joint positions in metres.
//
// An ASF file describes the bones at the rest pose: bone b has a unit
// direction d_b (global axes), a length ℓ_b, and a local frame C_b given as
// Euler angles (`axis 0 0 20 XYZ`: rotate about X first, then Y, then Z in
// fixed axes, so C = Rz·Ry·Rx). An AMC frame gives each bone's degrees of
// freedom (`dof rx ry rz`), applied in the ASF's dof order the same way:
// M_b = R_last ··· R_first. Forward kinematics, parents before children:
//
//   (A1) L_b = C_b · M_b · C_b⁻¹                 local rotation of bone b
//   (A2) R_b = R_parent(b) · L_b                 global rotation
//   (A3) e_b = e_parent(b) + ℓ_b · R_b · d_b      end point of bone b
//   (A4) R_root = C_root · M_root · C_root⁻¹,    e_root = (TX, TY, TZ)
//
// where C_root comes from `:root orientation` in `:root axis` order and M_root
// from the AMC root RX RY RZ in the same order. Bones may also carry
// translation dofs tx ty tz (added as R_parent·C_b·t) and `l` (added to ℓ_b).
// Lengths and root translations are in ASF units: metres = value ·
// 0.0254 / `:units length` (CMU: length 0.45, so × 0.056444).
//
//   absl::StatusOr<AsfSkeleton> asf = ReadAsf("07-walk.asf");
//   absl::StatusOr<double> femur_m = asf->BoneLengthM("lfemur");  // 0.3909
//   absl::StatusOr<motion::Recording> walk = ReadAsfAmc("02.asf", "02_01_walk.amc", {});
#ifndef MOCAP_CORE_IO_ASF_AMC_READER_H_
#define MOCAP_CORE_IO_ASF_AMC_READER_H_

#include <string>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/io/axis_rotation.h"
#include "core/io/skeleton_choice.h"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"

namespace mocap::io {

// One degree of freedom of an ASF bone or of the root.
enum class AsfDof { kRx, kRy, kRz, kTx, kTy, kTz, kL };

// Parent index of a bone attached to the root.
inline constexpr int kAsfRoot = -1;

// A dof's allowed range, radians for rotations, metres for translations.
struct AsfLimit {
  double min = 0.0;
  double max = 0.0;
};

struct AsfBone {
  int id = 0;                                           // `id`, as in the file
  std::string name;                                     // `name`
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();  // d_b, unit, global axes at rest
  double length_m = 0.0;                                // ℓ_b, metres
  Eigen::Vector3d axis_rad = Eigen::Vector3d::Zero();   // `axis` angles about X, Y, Z, radians
  std::vector<CoordinateAxis> axis_order;               // order the axis angles apply in
  Eigen::Matrix3d axis_rotation = Eigen::Matrix3d::Identity();  // C_b
  std::vector<AsfDof> dofs;                                     // `dof`, in file order
  std::vector<AsfLimit> limits;                                 // one per dof, or empty
  int parent = kAsfRoot;                                        // index into AsfSkeleton::bones
  int first_value = 0;  // index of this bone's first dof in AmcFrame::values
};

struct AsfRoot {
  std::vector<AsfDof> order;                                    // `order`: the AMC root line
  std::vector<CoordinateAxis> axis_order;                       // `axis`
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();         // `position`, metres
  Eigen::Vector3d orientation_rad = Eigen::Vector3d::Zero();    // `orientation`, radians
  Eigen::Matrix3d axis_rotation = Eigen::Matrix3d::Identity();  // C_root
};

// A parsed ASF file with every length in metres and every angle in radians.
struct AsfSkeleton {
  std::string path;               // the file it came from
  std::string name;               // `:name`
  double length_to_m = 0.0;       // metres per ASF length unit: 0.0254 / `:units length`
  bool angles_in_degrees = true;  // `:units angle`; AMC values follow it unless the AMC says
  AsfRoot root;
  std::vector<AsfBone> bones;          // in file order
  std::vector<int> topological_order;  // bone indices, every parent before its children
  int value_count = 0;                 // values in an AmcFrame: root order, then each bone's dofs

  // Index of the bone with this name, or -1.
  int FindBone(absl::string_view bone_name) const;
  // Length in metres of the named bone; NOT_FOUND naming it.
  absl::StatusOr<double> BoneLengthM(absl::string_view bone_name) const;
};

// One AMC frame: the root's values in root.order, then each bone's dof values
// in bone order (bones[b].first_value ...); radians and metres.
struct AmcFrame {
  int number = 0;  // the frame number in the file
  Eigen::VectorXd values;
};

struct AsfAmcOptions {
  double rate_hz = 120.0;  // frame rate, Hz; AMC files store none, CMU captured at 120 Hz
  int decimation = 1;      // keep frames 0, n, 2n, ... (the D-Mocap protocol uses 4: 30 Hz)
  SkeletonChoice skeleton = SkeletonChoice::kCmu21;  // cmu21, or root + every ASF bone
  // false: cmu21 joints are the ASF bone ends of design.md, so Spine1-Neck1,
  //   Spine1-LeftArm/RightArm and LeftHand-LeftHandIndex1 (and right) each span
  //   two ASF bones (thorax, lwrist/rwrist in between) and flex with the
  //   joint between them (02_01: up to 2.6 mm at the wrists, 0.3 mm at the neck).
  // true: as the CMU BVH conversions (02_01.bvh) place them: thorax, lwrist
  //   and rwrist get length 0 (their rotations stay), every cmu21 bone is
  //   rigid, and the joints equal the BVH's (to its 4-decimal rounding).
  bool match_cmu_bvh = false;

  // INVALID_ARGUMENT unless rate_hz is finite and > 0 and decimation ≥ 1.
  absl::Status Validate() const;
};

// Reads an ASF skeleton. NOT_FOUND for a missing file; INVALID_ARGUMENT
// "PATH:LINE: problem" for anything malformed (unknown keyword or dof, wrong
// value count, non-number, duplicate or unknown bone in :hierarchy, a bone
// not connected to the root, no bones).
absl::StatusOr<AsfSkeleton> ReadAsf(const std::string& path);

// Reads the frames of an AMC file for this skeleton. Every bone with dofs and
// the root must appear once per frame with exactly its dof count; frame
// numbers must count up by one. Errors as ReadAsf, except that a file ending
// inside its last frame (bones missing from it, or its last line cut short or
// unreadable), when an earlier frame is complete, keeps the complete frames
// and appends "PATH:LINE: ..." to warnings (when given).
absl::StatusOr<std::vector<AmcFrame>> ReadAmc(const std::string& path, const AsfSkeleton& asf,
                                              std::vector<std::string>* warnings = nullptr);

// Forward kinematics (A1)-(A4) of one frame: column 0 is the root, column
// 1 + b the end point of bone b; metres. The frame must come from ReadAmc
// with this skeleton (values.size() == value_count).
motion::Positions AsfForwardKinematics(const AsfSkeleton& asf, const AmcFrame& frame);

// The skeleton with the joint "root" and one joint per bone, named after the
// bone, at the bone's end point; joint index 1 + b for bone b. Lower-limb
// angles where the CMU bone names are present.
absl::StatusOr<skeleton::Skeleton> AsfFullSkeleton(const AsfSkeleton& asf);

// Per cmu21 joint, the AsfForwardKinematics column it takes (design.md: Hips =
// root, LeftUpLeg = end of lhipjoint, LeftLeg = end of lfemur, ...).
// INVALID_ARGUMENT naming the first bone the ASF lacks.
absl::StatusOr<std::vector<int>> AsfCmu21Columns(const AsfSkeleton& asf);

// The ASF bones that the CMU BVH conversions give zero length: thorax, lwrist, rwrist.
const std::vector<std::string>& BonesAbsentFromCmuBvh();

// ASF + AMC -> a Recording in metres: the chosen skeleton, frame k (of the
// kept ones, original index i) at motion::UniformTimeUs(i, rate_hz), all
// confidences 1, nominal rate rate_hz / decimation, source "ASF+AMC".
absl::StatusOr<motion::Recording> ReadAsfAmc(const std::string& asf_path,
                                             const std::string& amc_path,
                                             const AsfAmcOptions& options = {});

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_ASF_AMC_READER_H_
