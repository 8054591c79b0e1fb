// A Skeleton is a named tree of joints: joint names, each joint's parent, the
// bones (one per non-root joint, parent -> child) and the clinical angles the
// joint set supports.
//
// Joints are indexed 0..J-1 in the order a capture station sends them; a
// joint's parent is another index, or kNoParent for the one root. Bone m is the
// segment from parents()[child] to child for the m-th non-root joint in index
// order, so bone order is fixed by joint order.
//
//   absl::StatusOr<Skeleton> s = Skeleton::Create("arm", {"Shoulder", "Elbow", "Wrist"}, {-1, 0,
//   1}); int elbow = s->FindJoint("Elbow");       // 1 s->bones()[1].name;                       //
//   "Elbow-Wrist"
#ifndef MOCAP_CORE_SKELETON_SKELETON_H_
#define MOCAP_CORE_SKELETON_SKELETON_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace mocap::skeleton {

inline constexpr int kNoParent = -1;
inline constexpr int kNoJoint = -1;

// A rigid segment between two joints; its length is what the optimiser keeps.
struct Bone {
  int parent = kNoJoint;  // proximal joint index
  int child = kNoJoint;   // distal joint index
  std::string name;       // "Parent-Child", from the joint names
};

// The clinical angle families; each names the joints it reads in
// AngleDefinition. Conventions (signs, zero) are documented in core/angles.
enum class AngleKind {
  kHipFlexion,           // + flexion, - extension (sagittal, pelvis frame)
  kHipAbduction,         // + abduction, - adduction (JCS)
  kKneeFlexion,          // 0 straight, + flexion, - hyperextension
  kElbowFlexion,         // 0 straight, + flexion (unsigned)
  kTrunkFlexion,         // + forward lean of the trunk against the vertical
  kTrunkLateralFlexion,  // + lean to the right against the vertical
};

enum class Side { kLeft, kRight, kCentre };

// One angle a skeleton supports and the joints it is computed from.
// Pelvis joints (left_hip, right_hip, spine) build the pelvis frame; the
// proximal -> middle -> distal chain is the limb: hip angles read the thigh
// proximal = hip, distal = knee; knee and elbow flexion read hip, knee, ankle
// or shoulder, elbow, wrist. For trunk angles proximal is the trunk's base and
// distal its top. Unused roles are kNoJoint.
struct AngleDefinition {
  std::string name;  // e.g. "left_hip_flexion"
  AngleKind kind = AngleKind::kHipFlexion;
  Side side = Side::kCentre;
  int left_hip = kNoJoint;
  int right_hip = kNoJoint;
  int spine = kNoJoint;  // cranial pelvis reference; kNoJoint: global vertical
  int proximal = kNoJoint;
  int middle = kNoJoint;
  int distal = kNoJoint;
  // Knee flexion only: measured in the pelvis' sagittal plane (thigh and
  // shank projected onto the plane normal to the hip line) instead of in 3-D,
  // so that a straight leg with a valgus or varus tilt, common in depth-sensor
  // skeletons, reads 0 rather than ± the tilt. The sensor skeletons use it.
  bool sagittal = false;
  // Hip flexion only, degrees in (−90, 90): added to (A5) so that upright
  // standing reads 0. The reduced pelvis frame's cranial reference (hip
  // centres → spine joint) is not the pelvis' neutral: on joint-centre
  // skeletons a standing thigh lies some degrees posterior of that line.
  // kinect_v2 measures it (core/skeleton/builtin.cc); 0 elsewhere.
  double flexion_offset_deg = 0.0;
};

class Skeleton final {
 public:
  // Copyable and movable value type.
  Skeleton() = default;

  // Validates and builds a skeleton: at least one joint, unique non-empty
  // names, parents in range, exactly one root, and no cycles (a tree).
  // Errors are INVALID_ARGUMENT naming the offending joint.
  static absl::StatusOr<Skeleton> Create(std::string name, std::vector<std::string> joint_names,
                                         std::vector<int> parents);

  const std::string& name() const { return name_; }
  int joint_count() const { return static_cast<int>(joint_names_.size()); }
  int bone_count() const { return static_cast<int>(bones_.size()); }
  const std::vector<std::string>& joint_names() const { return joint_names_; }
  const std::vector<int>& parents() const { return parents_; }
  int root() const { return root_; }
  const std::vector<Bone>& bones() const { return bones_; }
  const std::vector<AngleDefinition>& angles() const { return angles_; }

  // Index of the joint with this exact name, or kNoJoint.
  int FindJoint(absl::string_view joint_name) const;
  // Like FindJoint, but NOT_FOUND naming the joint and the skeleton.
  absl::StatusOr<int> JointIndex(absl::string_view joint_name) const;

  // Joints in an order where every parent comes before its children (root
  // first); forward kinematics and tree walks use it.
  const std::vector<int>& topological_order() const { return order_; }

  // Sets the angles this skeleton supports; each joint index must be in range
  // (INVALID_ARGUMENT otherwise).
  absl::Status SetAngles(std::vector<AngleDefinition> angles);

 private:
  std::string name_;
  std::vector<std::string> joint_names_;
  std::vector<int> parents_;
  int root_ = kNoJoint;
  std::vector<Bone> bones_;
  std::vector<int> order_;
  std::vector<AngleDefinition> angles_;
};

// Fills the standard lower-limb angles (hip flexion, hip abduction, knee
// flexion, left and right) from named joints; a joint name that is empty or
// absent in the skeleton leaves out the angles that need it. Used by the
// built-in skeletons and by readers that build skeletons from files.
std::vector<AngleDefinition> LowerLimbAngles(const Skeleton& skeleton, absl::string_view left_hip,
                                             absl::string_view right_hip, absl::string_view spine,
                                             absl::string_view left_knee,
                                             absl::string_view right_knee,
                                             absl::string_view left_ankle,
                                             absl::string_view right_ankle);

}  // namespace mocap::skeleton

#endif  // MOCAP_CORE_SKELETON_SKELETON_H_
