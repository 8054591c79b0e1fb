mocap_test(angles_test SOURCES joint_angles_test.cc DEPS mocap::angles mocap::skeleton mocap::motion)

# The no-allocation proof: joint_angles.cc compiled again into this binary
# with EIGEN_RUNTIME_NO_MALLOC and NDEBUG off (Eigen's malloc check is an
# eigen_assert). It links no other Eigen-using library of ours.
mocap_test(angles_no_malloc_test
  SOURCES joint_angles_no_malloc_test.cc "${PROJECT_SOURCE_DIR}/core/angles/joint_angles.cc"
  DEPS mocap::skeleton Eigen3::Eigen absl::status absl::statusor absl::strings)
target_compile_definitions(angles_no_malloc_test PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(angles_no_malloc_test PRIVATE -UNDEBUG)

# Standing angles on the real recordings of ../shared/data (skips where absent).
mocap_test(angles_standing_test SOURCES standing_angles_test.cc
  DEPS mocap::angles mocap::io mocap::skeleton mocap::motion)
