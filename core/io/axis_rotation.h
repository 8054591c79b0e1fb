// Elementary rotations about the coordinate axes, the building block of the
// Euler-angle conventions of ASF/AMC and BVH.
//
//   Rx(a) = [1 0 0; 0 c -s; 0 s c],  Ry(a) = [c 0 s; 0 1 0; -s 0 c],
//   Rz(a) = [c -s 0; s c 0; 0 0 1]   (c = cos a, s = sin a; right-handed,
//   a vector rotated counter-clockwise looking down the axis).
//
//   Eigen::Matrix3d r = AxisRotation(CoordinateAxis::kZ, M_PI / 2);
//   r * Eigen::Vector3d::UnitX();  // (0, 1, 0)
#ifndef MOCAP_CORE_IO_AXIS_ROTATION_H_
#define MOCAP_CORE_IO_AXIS_ROTATION_H_

#include "Eigen/Core"

namespace mocap::io {

enum class CoordinateAxis { kX = 0, kY = 1, kZ = 2 };

// The rotation by angle_rad about the axis.
Eigen::Matrix3d AxisRotation(CoordinateAxis axis, double angle_rad);

inline constexpr double kDegreesToRadians = 3.14159265358979323846 / 180.0;

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_AXIS_ROTATION_H_
