#include "core/pipeline/joint_placement.h"

#include <cmath>

namespace mocap::pipeline {
namespace {

// n(v), or zero when v has no direction.
Eigen::Vector3d Direction(const Eigen::Vector3d& v) {
  const double norm = v.norm();
  return norm > 1e-9 && std::isfinite(norm) ? Eigen::Vector3d(v / norm) : Eigen::Vector3d::Zero();
}

}  // namespace

JointPlacement::JointPlacement(const skeleton::Skeleton& skeleton)
    : order_(skeleton.topological_order()),
      parent_(skeleton.parents()),
      bone_of_(skeleton.joint_count(), -1),
      first_child_(skeleton.joint_count(), 0),
      child_count_(skeleton.joint_count(), 0),
      known_(skeleton.joint_count(), 0) {
  const int J = skeleton.joint_count();
  for (int m = 0; m < skeleton.bone_count(); ++m) bone_of_[skeleton.bones()[m].child] = m;
  for (int j = 0; j < J; ++j) {
    if (parent_[j] != skeleton::kNoParent) ++child_count_[parent_[j]];
  }
  for (int j = 1; j < J; ++j) first_child_[j] = first_child_[j - 1] + child_count_[j - 1];
  children_.assign(J > 0 ? first_child_[J - 1] + child_count_[J - 1] : 0, 0);
  std::vector<int> filled(J, 0);
  for (int j = 0; j < J; ++j) {
    const int p = parent_[j];
    if (p != skeleton::kNoParent) children_[first_child_[p] + filled[p]++] = j;
  }
}

int JointPlacement::Place(const Eigen::VectorXd& bone_lengths_m, motion::Positions& pose_m) {
  const int J = static_cast<int>(known_.size());
  int unknown = 0;
  for (int j = 0; j < J; ++j) {
    known_[j] = pose_m.col(j).allFinite() ? 1 : 0;
    unknown += known_[j] ? 0 : 1;
  }
  if (unknown == 0) return 0;
  for (const int j : order_) {
    if (known_[j]) continue;
    const int p = parent_[j];
    Eigen::Vector3d placed = Eigen::Vector3d::Zero();
    if (p == skeleton::kNoParent) {
      // The root: its known children's mean, else every known joint's.
      int n = 0;
      for (int c = 0; c < child_count_[j]; ++c) {
        const int child = children_[first_child_[j] + c];
        if (known_[child]) {
          placed += pose_m.col(child);
          ++n;
        }
      }
      if (n == 0) {
        for (int k = 0; k < J; ++k) {
          if (known_[k]) {
            placed += pose_m.col(k);
            ++n;
          }
        }
      }
      if (n > 0) placed /= n;
    } else {
      const Eigen::Vector3d parent = pose_m.col(p);
      const double length =
          bone_lengths_m.size() > bone_of_[j] && std::isfinite(bone_lengths_m[bone_of_[j]])
              ? bone_lengths_m[bone_of_[j]]
              : 0.0;
      Eigen::Vector3d direction = Eigen::Vector3d::Zero();
      for (int c = 0; c < child_count_[j] && direction.isZero(); ++c) {
        const int child = children_[first_child_[j] + c];
        if (known_[child]) direction = Direction(pose_m.col(child) - parent);  // (J1)
      }
      if (direction.isZero() && parent_[p] != skeleton::kNoParent) {
        direction = Direction(parent - pose_m.col(parent_[p]));  // (J2)
      }
      placed = parent + length * direction;  // (J3) when direction is zero
    }
    pose_m.col(j) = placed;
    known_[j] = 1;
  }
  return unknown;
}

}  // namespace mocap::pipeline
