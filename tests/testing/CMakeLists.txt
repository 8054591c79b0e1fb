# Small helpers every test may use: matrix comparison, StatusIs, shared data,
# the checkpoint codecs' round trip (codec_round_trip.h).
add_library(mocap_testing STATIC eigen_matchers.cc shared_data.cc codec_round_trip.h)
add_library(mocap::testing ALIAS mocap_testing)
target_include_directories(mocap_testing PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(mocap_testing PUBLIC mocap::base Eigen3::Eigen absl::status absl::statusor absl::strings
  GTest::gmock)
target_compile_definitions(mocap_testing PRIVATE
  MOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
mocap_set_warnings(mocap_testing)
