mocap_core_library(skeleton
  SOURCES skeleton.cc builtin.cc
  HEADERS skeleton.h builtin.h
  DEPS absl::status absl::statusor absl::strings absl::flat_hash_set)
