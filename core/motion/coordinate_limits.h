// kMaxAbsCoordinateM: the largest coordinate a body joint of a depth sensor's
// scene can have. A joint with a coordinate beyond ±kMaxAbsCoordinateM (or not
// finite) is missing for that frame: the wire conversion counts and zeroes it
// (proto/wire/frame_conversion.h), the filter bank predicts it only
// (core/filters/filter_bank.h), and the server's --max_abs_coordinate_m
// defaults to it.
//
//   if (!(std::abs(coordinate_m) <= motion::kMaxAbsCoordinateM)) { /* joint missing */ }
#ifndef MOCAP_CORE_MOTION_COORDINATE_LIMITS_H_
#define MOCAP_CORE_MOTION_COORDINATE_LIMITS_H_

namespace mocap::motion {

// Metres; a scene is a few metres across, so 100 m is absurd for a joint, not
// a tight bound.
inline constexpr double kMaxAbsCoordinateM = 100.0;

}  // namespace mocap::motion

#endif  // MOCAP_CORE_MOTION_COORDINATE_LIMITS_H_
