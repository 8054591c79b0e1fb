# core/base: what every core folder may use; today the always-on check
# MOCAP_CHECK_OK (check.h).
mocap_core_library(base
  SOURCES check.cc
  HEADERS check.h
  DEPS absl::status absl::core_headers)
