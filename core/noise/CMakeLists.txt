mocap_core_library(noise
  SOURCES awgn.cc dmocap.cc noise_model.cc
  HEADERS awgn.h dmocap.h noise_model.h
  DEPS mocap::motion Eigen3::Eigen absl::status absl::statusor absl::strings)
