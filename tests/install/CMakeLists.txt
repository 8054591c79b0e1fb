# cmake --install puts mocap_core in place; a consumer outside this build finds
# it with find_package(mocap_core), links mocap::core and runs.
add_test(NAME Install.ConsumerBuildsAgainstInstalledCore
  COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/check_install.sh"
          "${PROJECT_BINARY_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/consumer"
          "${CMAKE_CXX_COMPILER}")
set_tests_properties(Install.ConsumerBuildsAgainstInstalledCore PROPERTIES
  LABELS install TIMEOUT 300)
