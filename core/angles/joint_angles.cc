#include "core/angles/joint_angles.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <utility>

#include "Eigen/Geometry"
#include "absl/strings/str_cat.h"

namespace mocap::angles {
namespace {

using skeleton::AngleDefinition;
using skeleton::AngleKind;
using skeleton::kNoJoint;
using skeleton::Side;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;
constexpr double kHalfPi = 0.5 * kPi;
constexpr double kDegreesPerRadian = 180.0 / kPi;
// Shorter vectors (metres, or the unit-free up vector) have no direction.
constexpr double kMinLength = 1e-9;

// n(v) into *unit; false when v is not finite or too short to have a direction.
bool Normalise(const Eigen::Vector3d& v, Eigen::Vector3d* unit) {
  const double length = v.norm();
  if (!std::isfinite(length) || length < kMinLength) return false;
  *unit = v / length;
  return true;
}

// Position of a joint, false when absent or missing (non-finite).
bool Joint(const motion::Positions& positions_m, int joint, Eigen::Vector3d* position) {
  if (joint < 0 || joint >= positions_m.cols()) return false;
  *position = positions_m.col(joint);
  return position->allFinite();
}

// Direction n(to − from) between two joints.
bool Direction(const motion::Positions& positions_m, int from, int to, Eigen::Vector3d* unit) {
  Eigen::Vector3d a, b;
  return Joint(positions_m, from, &a) && Joint(positions_m, to, &b) && Normalise(b - a, unit);
}

double Clamp(double value) { return std::min(1.0, std::max(-1.0, value)); }

struct PelvisFrame {
  Eigen::Vector3d x;  // anterior
  Eigen::Vector3d y;  // cranial
  Eigen::Vector3d z;  // right
};

bool BuildPelvisFrame(const AngleDefinition& angle, const motion::Positions& positions_m,
                      const Eigen::Vector3d& up, PelvisFrame* frame) {
  Eigen::Vector3d left, right;
  if (!Joint(positions_m, angle.left_hip, &left) || !Joint(positions_m, angle.right_hip, &right)) {
    return false;
  }
  if (!Normalise(right - left, &frame->z)) return false;  // (A1)
  Eigen::Vector3d cranial = up;                           // (A2) no spine: global up
  if (angle.spine != kNoJoint) {
    Eigen::Vector3d spine;
    if (!Joint(positions_m, angle.spine, &spine)) return false;
    cranial = spine - 0.5 * (right + left);  // (A2)
  }
  if (!Normalise(cranial - cranial.dot(frame->z) * frame->z, &frame->y)) return false;  // (A3)
  frame->x = frame->y.cross(frame->z);                                                  // (A4)
  return true;
}

// (A6), (A10): the second angle of a unit direction, in radians, from its
// lateral component (+ away from the midline or to the right) and its
// component along the segment's neutral direction.
double Secondary(AbductionConvention convention, double lateral, double vertical) {
  return convention == AbductionConvention::kJointCoordinateSystem ? std::asin(Clamp(lateral))
                                                                   : std::atan2(lateral, vertical);
}

double HipAngle(const AngleDefinition& angle, const motion::Positions& positions_m,
                const JointAngles::Options& options) {
  PelvisFrame frame;
  Eigen::Vector3d d;
  if (!BuildPelvisFrame(angle, positions_m, options.up, &frame) ||
      !Direction(positions_m, angle.proximal, angle.distal, &d)) {
    return kNaN;
  }
  const double d_x = d.dot(frame.x);
  const double d_y = d.dot(frame.y);
  const double d_z = d.dot(frame.z);
  if (angle.kind == AngleKind::kHipFlexion) {
    // (A5) on (−90°, 270°]: a thigh raised past the horizontal goes on
    // increasing instead of wrapping from +180° to −180°.
    double theta = std::atan2(d_x, -d_y) + angle.flexion_offset_deg / kDegreesPerRadian;
    if (theta <= -kHalfPi) theta += 2.0 * kPi;
    if (theta > 3.0 * kHalfPi) theta -= 2.0 * kPi;
    return theta;
  }
  // (A6) lateral is + away from the midline: +z for the right leg, −z for the left.
  const double lateral = angle.side == Side::kLeft ? -d_z : d_z;
  return Secondary(options.abduction, lateral, -d_y);
}

double KneeAngle(const AngleDefinition& angle, const motion::Positions& positions_m,
                 const JointAngles::Options& options) {
  PelvisFrame frame;
  Eigen::Vector3d u, w;
  if (!BuildPelvisFrame(angle, positions_m, options.up, &frame) ||
      !Direction(positions_m, angle.proximal, angle.middle, &u) ||
      !Direction(positions_m, angle.middle, angle.distal, &w)) {
    return kNaN;
  }
  if (angle.sagittal) {
    // (A7s) u, w projected onto the plane normal to z_p; the signed angle
    // between them, + flexion.
    const Eigen::Vector3d us = u - u.dot(frame.z) * frame.z;
    const Eigen::Vector3d ws = w - w.dot(frame.z) * frame.z;
    if (us.norm() < kMinLength || ws.norm() < kMinLength) return kNaN;
    return std::atan2(-us.cross(ws).dot(frame.z), us.dot(ws));
  }
  const double magnitude = std::acos(Clamp(u.dot(w)));
  return -u.cross(w).dot(frame.z) < 0.0 ? -magnitude : magnitude;  // (A7)
}

double ElbowAngle(const AngleDefinition& angle, const motion::Positions& positions_m) {
  Eigen::Vector3d u, w;
  if (!Direction(positions_m, angle.proximal, angle.middle, &u) ||
      !Direction(positions_m, angle.middle, angle.distal, &w)) {
    return kNaN;
  }
  return std::acos(Clamp(u.dot(w)));  // (A8)
}

double TrunkAngle(const AngleDefinition& angle, const motion::Positions& positions_m,
                  const JointAngles::Options& options) {
  PelvisFrame frame;
  Eigen::Vector3d t;
  if (!BuildPelvisFrame(angle, positions_m, options.up, &frame) ||
      !Direction(positions_m, angle.proximal, angle.distal, &t)) {
    return kNaN;
  }
  const double t_y = t.dot(frame.y);
  if (angle.kind == AngleKind::kTrunkFlexion) return std::atan2(t.dot(frame.x), t_y);  // (A9)
  return Secondary(options.abduction, t.dot(frame.z), t_y);                            // (A10)
}

double AngleRadians(const AngleDefinition& angle, const motion::Positions& positions_m,
                    const JointAngles::Options& options) {
  switch (angle.kind) {
    case AngleKind::kHipFlexion:
    case AngleKind::kHipAbduction:
      return HipAngle(angle, positions_m, options);
    case AngleKind::kKneeFlexion:
      return KneeAngle(angle, positions_m, options);
    case AngleKind::kElbowFlexion:
      return ElbowAngle(angle, positions_m);
    case AngleKind::kTrunkFlexion:
    case AngleKind::kTrunkLateralFlexion:
      return TrunkAngle(angle, positions_m, options);
  }
  return kNaN;
}

// INVALID_ARGUMENT unless every joint the kind reads is set and in range.
absl::Status CheckDefinition(const AngleDefinition& angle, int joint_count) {
  const bool pelvis = angle.kind != AngleKind::kElbowFlexion;
  const bool middle =
      angle.kind == AngleKind::kKneeFlexion || angle.kind == AngleKind::kElbowFlexion;
  const std::pair<const char*, int> roles[] = {{"left_hip", pelvis ? angle.left_hip : 0},
                                               {"right_hip", pelvis ? angle.right_hip : 0},
                                               {"proximal", angle.proximal},
                                               {"middle", middle ? angle.middle : 0},
                                               {"distal", angle.distal}};
  for (const auto& [role, joint] : roles) {
    if (joint < 0 || joint >= joint_count) {
      return absl::InvalidArgumentError(absl::StrCat("angle '", angle.name, "' needs a ", role,
                                                     " joint in [0, ", joint_count, "), got ",
                                                     joint));
    }
  }
  if (angle.spine != kNoJoint && (angle.spine < 0 || angle.spine >= joint_count)) {
    return absl::InvalidArgumentError(
        absl::StrCat("angle '", angle.name, "': spine joint ", angle.spine, " is out of range"));
  }
  if (!(std::abs(angle.flexion_offset_deg) < 90.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("angle '", angle.name, "': flexion_offset_deg must be in (-90, 90), got ",
                     angle.flexion_offset_deg));
  }
  if (angle.kind == AngleKind::kHipAbduction && angle.side == Side::kCentre) {
    return absl::InvalidArgumentError(
        absl::StrCat("hip abduction '", angle.name, "' needs a left or right side"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status JointAngles::Options::Validate() const {
  if (!up.allFinite() || up.norm() < kMinLength) {
    return absl::InvalidArgumentError("up must be a finite vector of non-zero length");
  }
  return absl::OkStatus();
}

absl::StatusOr<JointAngles> JointAngles::Create(const skeleton::Skeleton& skeleton,
                                                const Options& options) {
  return Create(skeleton.angles(), skeleton.joint_count(), options);
}

absl::StatusOr<JointAngles> JointAngles::Create(std::vector<skeleton::AngleDefinition> definitions,
                                                int joint_count, const Options& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  for (const AngleDefinition& angle : definitions) {
    if (absl::Status status = CheckDefinition(angle, joint_count); !status.ok()) return status;
  }
  return JointAngles(std::move(definitions), joint_count, options);
}

JointAngles::JointAngles(std::vector<skeleton::AngleDefinition> definitions, int joint_count,
                         const Options& options)
    : definitions_(std::move(definitions)), joint_count_(joint_count), options_(options) {}

double JointAngles::AngleDeg(int index, const motion::Positions& positions_m) const {
  if (positions_m.cols() != joint_count_) return kNaN;
  return kDegreesPerRadian * AngleRadians(definitions_[index], positions_m, options_);
}

void JointAngles::Compute(const motion::Positions& positions_m,
                          Eigen::Ref<Eigen::VectorXd> angles_deg) const {
  assert(angles_deg.size() == angle_count());
  for (int i = 0; i < angle_count(); ++i) angles_deg[i] = AngleDeg(i, positions_m);
}

}  // namespace mocap::angles
