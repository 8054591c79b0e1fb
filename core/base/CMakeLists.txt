# core/base: what every core folder may use: the always-on check
# MOCAP_CHECK_OK (check.h) and the checkpoint byte codec (byte_codec.h).
mocap_core_library(base
  SOURCES check.cc byte_codec.cc
  HEADERS check.h byte_codec.h
  DEPS Eigen3::Eigen absl::status absl::strings absl::core_headers)
