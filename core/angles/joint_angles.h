// JointAngles computes a skeleton's clinical joint angles, in degrees, from one
// pose of joint centres, with the reduced vector definitions of
// algorithms.md §5.2 (there are no markers to build full segment frames).
//
// Pelvis frame, from the hip centres H_R, H_L and a cranial reference:
//
//   (A1) z_p = n(H_R − H_L)                                   right
//   (A2) u   = S − (H_R + H_L)/2, or Options::up when the angle has no spine joint
//   (A3) y_p = n(u − (u·z_p) z_p)                             cranial
//   (A4) x_p = y_p × z_p                                      anterior     (n(·) = v/‖v‖)
//
// Hip, thigh direction d = n(K − H) of the side (neutral d ≈ (0, −1, 0)):
//
//   (A5) flexion (+) / extension (−)    θ = atan2(d·x_p, −d·y_p) + β   both sides,
//                                       β the definition's flexion_offset_deg
//                                       (standing reads 0; kinect_v2 15°, else 0)
//   (A6) abduction (+) / adduction (−)  JCS (default): right asin(d·z_p), left asin(−d·z_p)
//                                       frontal projection: right atan2(d·z_p, −d·y_p),
//                                       left atan2(−d·z_p, −d·y_p); the two agree only
//                                       near zero flexion
//
// Knee, u = n(K − H), w = n(A − K):
//
//   (A7) flexion θ = sign(−(u × w)·z_p) · acos(clamp(u·w, −1, 1)); 0 straight, + flexion,
//        − hyperextension; sign(0) = +
//
// Elbow, u = n(E − S), w = n(W − E) (shoulder, elbow, wrist):
//
//   (A8) flexion θ = acos(clamp(u·w, −1, 1)), unsigned, 0 straight
//
// Trunk, t = n(distal − proximal) (e.g. Hips → Neck1), against y_p, which is
// the global vertical made orthogonal to the hip line when the angle has no
// spine joint (as in the built-in skeletons):
//
//   (A9)  flexion θ = atan2(t·x_p, t·y_p); + forward lean
//   (A10) lateral flexion: JCS θ = asin(t·z_p), frontal projection atan2(t·z_p, t·y_p);
//         + lean to the right
//
// Every angle is NaN where it is undefined: a joint it reads is missing
// (non-finite position) or not in the pose, or a vector it normalises has
// zero length (coincident joints, u along the hip line). Never a crash.
// Compute allocates nothing.
//
//   absl::StatusOr<JointAngles> angles = JointAngles::Create(*skeleton::BuiltIn("lower6"), {});
//   Eigen::VectorXd angles_deg(angles->angle_count());
//   angles->Compute(frame.positions_m, angles_deg);  // skeleton's angle order
#ifndef MOCAP_CORE_ANGLES_JOINT_ANGLES_H_
#define MOCAP_CORE_ANGLES_JOINT_ANGLES_H_

#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/field_visitor.h"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"

namespace mocap::angles {

// How the second angle of a segment (hip abduction, trunk lateral flexion) is
// read from its direction; see (A6), (A10).
enum class AbductionConvention {
  kJointCoordinateSystem,  // asin of the lateral component: the ISB/Grood–Suntay JCS angle
  kFrontalProjection,      // atan2 in the frontal plane, common in Kinect work
};

class JointAngles final {
 public:
  struct Options {
    // Global up direction (any length > 0) of the recording's axes, used as u
    // (A2) by angles without a spine joint. CMU and Kinect data are y-up.
    Eigen::Vector3d up = Eigen::Vector3d::UnitY();
    // Hip abduction (A6) and trunk lateral flexion (A10).
    AbductionConvention abduction = AbductionConvention::kJointCoordinateSystem;

    // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("up", up);
      v("abduction", abduction);
    }

    // INVALID_ARGUMENT when up is not finite or has zero length.
    absl::Status Validate() const;
  };

  // Copyable and movable. The skeleton's angles() in their order.
  // INVALID_ARGUMENT on bad options or an angle without the joints its kind
  // reads (see Create below).
  static absl::StatusOr<JointAngles> Create(const skeleton::Skeleton& skeleton,
                                            const Options& options);
  // Any list of definitions over a joint_count-joint pose: hip angles need
  // left_hip, right_hip, proximal (hip), distal (knee) and a left or right
  // side; knee flexion also middle (knee, then distal = ankle); elbow flexion
  // proximal, middle, distal; trunk angles left_hip, right_hip, proximal,
  // distal. spine is optional. Indices must be < joint_count.
  static absl::StatusOr<JointAngles> Create(std::vector<skeleton::AngleDefinition> definitions,
                                            int joint_count, const Options& options);

  int angle_count() const { return static_cast<int>(definitions_.size()); }
  int joint_count() const { return joint_count_; }
  const std::vector<skeleton::AngleDefinition>& definitions() const { return definitions_; }
  const Options& options() const { return options_; }

  // Every angle in degrees into angles_deg (length angle_count(), asserted),
  // in definition order. A pose whose column count is not joint_count() gives
  // all NaN.
  void Compute(const motion::Positions& positions_m, Eigen::Ref<Eigen::VectorXd> angles_deg) const;
  // One angle in degrees (index in definition order).
  double AngleDeg(int index, const motion::Positions& positions_m) const;

 private:
  JointAngles(std::vector<skeleton::AngleDefinition> definitions, int joint_count,
              const Options& options);

  std::vector<skeleton::AngleDefinition> definitions_;
  int joint_count_ = 0;
  Options options_;
};

}  // namespace mocap::angles

#endif  // MOCAP_CORE_ANGLES_JOINT_ANGLES_H_
