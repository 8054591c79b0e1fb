mocap_core_library(synth
  SOURCES walk.cc
  HEADERS walk.h
  DEPS mocap::motion mocap::skeleton Eigen3::Eigen absl::status absl::statusor absl::strings)
