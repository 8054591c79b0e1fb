mocap_core_library(motion
  SOURCES motion.cc
  HEADERS motion.h coordinate_limits.h
  DEPS mocap::skeleton Eigen3::Eigen)
