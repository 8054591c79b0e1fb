mocap_core_library(optimise
  SOURCES differential_evolution.cc bone_objective.cc bone_projection.cc bone_length_estimator.cc
  HEADERS differential_evolution.h bone_objective.h bone_projection.h bone_length_estimator.h
  DEPS mocap::motion mocap::skeleton Eigen3::Eigen absl::status absl::statusor absl::strings
       absl::span absl::function_ref)
