mocap_core_library(optimise
  SOURCES differential_evolution.cc bone_objective.cc bone_projection.cc bone_length_estimator.cc
          simd_kernels.cc bone_length_estimator_codec.cc
  HEADERS differential_evolution.h aligned_columns.h bone_objective.h bone_projection.h
          bone_length_estimator.h bone_length_estimator_codec.h
  DEPS mocap::base mocap::motion mocap::skeleton Eigen3::Eigen absl::status absl::statusor absl::strings
       absl::span absl::function_ref)
# No fused multiply-add in the vector kernels: they must give the portable
# version's bits (simd_kernels.h), and GCC would contract a·b + c into FMA
# inside their AVX-512 code.
set_source_files_properties(simd_kernels.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
