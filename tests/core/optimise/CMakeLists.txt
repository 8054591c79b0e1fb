mocap_test(optimise_test
  SOURCES differential_evolution_test.cc bone_objective_test.cc bone_projection_test.cc
          bone_length_estimator_test.cc bone_length_estimator_codec_test.cc simd_kernels_test.cc
          aligned_columns_test.cc
  DEPS mocap::optimise mocap::motion mocap::skeleton)

# The no-allocation proof. The library sources are compiled again into this
# binary with EIGEN_RUNTIME_NO_MALLOC and NDEBUG off (Eigen's malloc check is
# an eigen_assert), so an Eigen heap allocation inside a guarded region aborts.
# It links no other Eigen-using library of ours, so every Eigen inline function
# in it is the checking one.
set(optimise_sources
  differential_evolution.cc bone_objective.cc bone_projection.cc bone_length_estimator.cc
  simd_kernels.cc)
list(TRANSFORM optimise_sources PREPEND "${PROJECT_SOURCE_DIR}/core/optimise/")
mocap_test(optimise_no_malloc_test
  SOURCES optimise_no_malloc_test.cc ${optimise_sources}
  DEPS mocap::skeleton Eigen3::Eigen absl::status absl::statusor absl::strings absl::span
       absl::function_ref)
target_compile_definitions(optimise_no_malloc_test PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(optimise_no_malloc_test PRIVATE -UNDEBUG)
set_source_files_properties(${PROJECT_SOURCE_DIR}/core/optimise/simd_kernels.cc
                            PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
