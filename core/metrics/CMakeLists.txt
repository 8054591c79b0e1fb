mocap_core_library(metrics
  SOURCES position_errors.cc bone_length_errors.cc angle_errors.cc alignment.cc
  HEADERS position_errors.h bone_length_errors.h angle_errors.h alignment.h
  DEPS mocap::motion mocap::skeleton Eigen3::Eigen absl::status absl::statusor absl::strings)
