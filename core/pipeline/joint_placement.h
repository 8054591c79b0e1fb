// JointPlacement puts every joint a pose does not know (a non-finite column:
// never observed, or not yet) where the skeleton says it must be, so that a
// refined frame is never NaN:
//
//   walk the joints parents first; an unknown joint j with parent p and bone
//   length L (0 while the length is unknown) goes to
//     (J1) x_j = x_p + L · n(x_c − x_p)    towards its first known child c, if any,
//     (J2) x_j = x_p + L · n(x_p − x_g)    else on along its parent's bone (g = p's parent),
//     (J3) x_j = x_p                       when neither direction exists;
//   an unknown root goes to the mean of its known children, else of every
//   known joint, else the origin.
//
// A placed joint is a guess from the body's shape, not a measurement: callers
// report it with a large position σ (kPlacedJointSigmaM) and flag it
// unobserved. Sized once per skeleton; Place allocates nothing.
//
//   JointPlacement placement(skeleton);
//   int placed = placement.Place(bone_lengths_m, pose_m);  // pose_m now finite
#ifndef MOCAP_CORE_PIPELINE_JOINT_PLACEMENT_H_
#define MOCAP_CORE_PIPELINE_JOINT_PLACEMENT_H_

#include <vector>

#include "Eigen/Core"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"

namespace mocap::pipeline {

// The position SD reported for a placed joint, metres: about a limb segment,
// "somewhere within reach of its neighbour".
inline constexpr double kPlacedJointSigmaM = 0.5;

class JointPlacement final {
 public:
  // Copyable and movable.
  JointPlacement() = default;
  explicit JointPlacement(const skeleton::Skeleton& skeleton);

  // Places every joint with a non-finite column of pose_m (3×J) from the
  // others and bone_lengths_m (per bone, NaN = unknown); returns how many.
  int Place(const Eigen::VectorXd& bone_lengths_m, motion::Positions& pose_m);

 private:
  std::vector<int> order_;        // parents first
  std::vector<int> parent_;       // per joint
  std::vector<int> bone_of_;      // per joint: the bone ending at it, −1 for the root
  std::vector<int> first_child_;  // per joint: children in [first_child_, first_child_ + n)
  std::vector<int> child_count_;
  std::vector<int> children_;  // all children, grouped by parent
  std::vector<char> known_;    // per joint, for the pose being placed
};

}  // namespace mocap::pipeline

#endif  // MOCAP_CORE_PIPELINE_JOINT_PLACEMENT_H_
