# core/base: what every core folder may use: the always-on check
# MOCAP_CHECK_OK (check.h), the checkpoint byte codec (byte_codec.h) and the
# Options field visitors' roles (field_visitor.h).
mocap_core_library(base
  SOURCES check.cc byte_codec.cc
  HEADERS check.h byte_codec.h field_visitor.h
  DEPS Eigen3::Eigen absl::status absl::strings absl::core_headers)
