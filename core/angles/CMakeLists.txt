mocap_core_library(angles
  SOURCES joint_angles.cc
  HEADERS joint_angles.h
  DEPS mocap::base mocap::motion mocap::skeleton Eigen3::Eigen absl::status absl::statusor
       absl::strings)
