#include "core/io/axis_rotation.h"

#include <cmath>

namespace mocap::io {

Eigen::Matrix3d AxisRotation(CoordinateAxis axis, double angle_rad) {
  const double c = std::cos(angle_rad);
  const double s = std::sin(angle_rad);
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  switch (axis) {
    case CoordinateAxis::kX:
      r << 1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c;
      break;
    case CoordinateAxis::kY:
      r << c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c;
      break;
    case CoordinateAxis::kZ:
      r << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
      break;
  }
  return r;
}

}  // namespace mocap::io
