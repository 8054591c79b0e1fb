#include "core/skeleton/skeleton.h"

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace mocap::skeleton {

absl::StatusOr<Skeleton> Skeleton::Create(std::string name, std::vector<std::string> joint_names,
                                          std::vector<int> parents) {
  const int joint_count = static_cast<int>(joint_names.size());
  if (joint_count == 0) {
    return absl::InvalidArgumentError(absl::StrCat("skeleton '", name, "' has no joints"));
  }
  if (parents.size() != joint_names.size()) {
    return absl::InvalidArgumentError(absl::StrCat("skeleton '", name, "' has ", joint_count,
                                                   " joint names but ", parents.size(),
                                                   " parents"));
  }
  absl::flat_hash_set<std::string> seen;
  int root = kNoJoint;
  for (int j = 0; j < joint_count; ++j) {
    if (joint_names[j].empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("skeleton '", name, "': joint ", j, " has an empty name"));
    }
    if (!seen.insert(joint_names[j]).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("skeleton '", name, "': joint name '", joint_names[j], "' is not unique"));
    }
    if (parents[j] == kNoParent) {
      if (root != kNoJoint) {
        return absl::InvalidArgumentError(absl::StrCat("skeleton '", name, "' has two roots: '",
                                                       joint_names[root], "' and '", joint_names[j],
                                                       "'"));
      }
      root = j;
    } else if (parents[j] < 0 || parents[j] >= joint_count || parents[j] == j) {
      return absl::InvalidArgumentError(absl::StrCat(
          "skeleton '", name, "': joint '", joint_names[j], "' has invalid parent ", parents[j]));
    }
  }
  if (root == kNoJoint) {
    return absl::InvalidArgumentError(absl::StrCat("skeleton '", name, "' has no root joint"));
  }

  // Breadth-first from the root: a joint never reached lies on a cycle.
  std::vector<std::vector<int>> children(joint_count);
  for (int j = 0; j < joint_count; ++j) {
    if (parents[j] != kNoParent) children[parents[j]].push_back(j);
  }
  std::vector<int> order = {root};
  order.reserve(joint_count);
  for (size_t i = 0; i < order.size(); ++i) {
    for (int child : children[order[i]]) order.push_back(child);
  }
  if (static_cast<int>(order.size()) != joint_count) {
    std::vector<bool> reached(joint_count, false);
    for (int j : order) reached[j] = true;
    const int lost =
        static_cast<int>(std::find(reached.begin(), reached.end(), false) - reached.begin());
    return absl::InvalidArgumentError(absl::StrCat("skeleton '", name, "': joint '",
                                                   joint_names[lost],
                                                   "' is not connected to the root (a cycle)"));
  }

  Skeleton skeleton;
  skeleton.name_ = std::move(name);
  skeleton.root_ = root;
  for (int j = 0; j < joint_count; ++j) {
    if (parents[j] == kNoParent) continue;
    skeleton.bones_.push_back(
        Bone{parents[j], j, absl::StrCat(joint_names[parents[j]], "-", joint_names[j])});
  }
  skeleton.joint_names_ = std::move(joint_names);
  skeleton.parents_ = std::move(parents);
  skeleton.order_ = std::move(order);
  return skeleton;
}

int Skeleton::FindJoint(absl::string_view joint_name) const {
  for (int j = 0; j < joint_count(); ++j) {
    if (joint_names_[j] == joint_name) return j;
  }
  return kNoJoint;
}

absl::StatusOr<int> Skeleton::JointIndex(absl::string_view joint_name) const {
  const int j = FindJoint(joint_name);
  if (j == kNoJoint) {
    return absl::NotFoundError(
        absl::StrCat("skeleton '", name_, "' has no joint named '", joint_name, "'"));
  }
  return j;
}

absl::Status Skeleton::SetAngles(std::vector<AngleDefinition> angles) {
  for (const AngleDefinition& angle : angles) {
    for (int joint : {angle.left_hip, angle.right_hip, angle.spine, angle.proximal, angle.middle,
                      angle.distal}) {
      if (joint != kNoJoint && (joint < 0 || joint >= joint_count())) {
        return absl::InvalidArgumentError(absl::StrCat("angle '", angle.name, "' of skeleton '",
                                                       name_, "' names joint ", joint,
                                                       ", out of range"));
      }
    }
  }
  angles_ = std::move(angles);
  return absl::OkStatus();
}

std::vector<AngleDefinition> LowerLimbAngles(const Skeleton& skeleton, absl::string_view left_hip,
                                             absl::string_view right_hip, absl::string_view spine,
                                             absl::string_view left_knee,
                                             absl::string_view right_knee,
                                             absl::string_view left_ankle,
                                             absl::string_view right_ankle) {
  const int lh = skeleton.FindJoint(left_hip);
  const int rh = skeleton.FindJoint(right_hip);
  const int sp = spine.empty() ? kNoJoint : skeleton.FindJoint(spine);
  const int lk = skeleton.FindJoint(left_knee);
  const int rk = skeleton.FindJoint(right_knee);
  const int la = skeleton.FindJoint(left_ankle);
  const int ra = skeleton.FindJoint(right_ankle);
  std::vector<AngleDefinition> angles;
  if (lh == kNoJoint || rh == kNoJoint) return angles;
  auto make = [&](const char* name, AngleKind kind, Side side, int hip, int knee, int ankle) {
    AngleDefinition angle;
    angle.name = name;
    angle.kind = kind;
    angle.side = side;
    angle.left_hip = lh;
    angle.right_hip = rh;
    angle.spine = sp;
    angle.proximal = hip;
    angle.middle = knee;
    angle.distal = ankle;
    return angle;
  };
  if (lk != kNoJoint && rk != kNoJoint) {
    angles.push_back(
        make("left_hip_flexion", AngleKind::kHipFlexion, Side::kLeft, lh, kNoJoint, lk));
    angles.push_back(
        make("right_hip_flexion", AngleKind::kHipFlexion, Side::kRight, rh, kNoJoint, rk));
    angles.push_back(
        make("left_hip_abduction", AngleKind::kHipAbduction, Side::kLeft, lh, kNoJoint, lk));
    angles.push_back(
        make("right_hip_abduction", AngleKind::kHipAbduction, Side::kRight, rh, kNoJoint, rk));
    if (la != kNoJoint && ra != kNoJoint) {
      angles.push_back(make("left_knee_flexion", AngleKind::kKneeFlexion, Side::kLeft, lh, lk, la));
      angles.push_back(
          make("right_knee_flexion", AngleKind::kKneeFlexion, Side::kRight, rh, rk, ra));
    }
  }
  return angles;
}

}  // namespace mocap::skeleton
