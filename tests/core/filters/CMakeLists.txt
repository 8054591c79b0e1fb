add_library(mocap_filters_test_util STATIC filter_test_util.cc)
target_link_libraries(mocap_filters_test_util PUBLIC mocap::motion mocap::skeleton Eigen3::Eigen
  GTest::gtest)
target_include_directories(mocap_filters_test_util PUBLIC "${PROJECT_SOURCE_DIR}")
mocap_set_warnings(mocap_filters_test_util)

# KalmanFilter6: the 6-state reference form of the per-axis filters, test
# support only (not in mocap_core).
add_library(mocap_filters_reference STATIC kalman_filter6.cc kalman_filter6.h)
target_link_libraries(mocap_filters_reference PUBLIC mocap::filters Eigen3::Eigen)
target_include_directories(mocap_filters_reference PUBLIC "${PROJECT_SOURCE_DIR}")
mocap_set_warnings(mocap_filters_reference)

mocap_test(filters_test
  SOURCES
    constant_velocity_model_test.cc
    kalman_filter_test.cc
    kalman_filter6_test.cc
    extended_kalman_filter_test.cc
    unscented_kalman_filter_test.cc
    tobit_kalman_filter_test.cc
    filter_bank_test.cc
    noise_estimator_test.cc
    rts_smoother_test.cc
    fixed_lag_smoother_test.cc
    one_euro_filter_test.cc
    butterworth_filter_test.cc
    filter_state_codec_test.cc
  DEPS mocap::filters mocap_filters_test_util mocap_filters_reference)

# No heap allocation per frame: the filters' sources are compiled again here
# with Eigen's runtime malloc check on (EIGEN_RUNTIME_NO_MALLOC, and no NDEBUG
# so that its eigen_assert fires), not linked from mocap::filters.
mocap_test(filters_allocation_test
  SOURCES filter_bank_allocation_test.cc ${MOCAP_FILTERS_SOURCE_FILES}
  DEPS mocap::motion Eigen3::Eigen absl::status absl::statusor absl::strings
    mocap_filters_test_util)
target_compile_definitions(filters_allocation_test PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(filters_allocation_test PRIVATE -UNDEBUG)
