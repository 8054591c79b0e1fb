// Uses the installed mocap_core: loads a built-in skeleton and measures a pose.
#include <cstdio>

#include "core/motion/motion.h"
#include "core/skeleton/builtin.h"

int main() {
  absl::StatusOr<mocap::skeleton::Skeleton> lower6 = mocap::skeleton::BuiltIn("lower6");
  if (!lower6.ok() || lower6->joint_count() != 6) {
    std::fprintf(stderr, "consumer: lower6 not available\n");
    return 1;
  }
  mocap::motion::Positions pose = mocap::motion::Positions::Zero(3, 6);
  pose(1, 1) = -0.42;  // LeftKnee 0.42 m below LeftHip
  const double thigh_m = mocap::motion::BoneLengths(*lower6, pose)[0];
  if (thigh_m < 0.4199 || thigh_m > 0.4201) {
    std::fprintf(stderr, "consumer: thigh %.4f m, expected 0.42\n", thigh_m);
    return 1;
  }
  std::printf("consumer: mocap_core works (%d joints, thigh %.2f m)\n", lower6->joint_count(),
              thigh_m);
  return 0;
}
