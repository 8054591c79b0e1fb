# cmake --install puts mocap_core in place; a consumer outside this build finds
# it with find_package(mocap_core), links mocap::core and runs.
add_test(NAME Install.ConsumerBuildsAgainstInstalledCore
  COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/check_install.sh"
          "${PROJECT_BINARY_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/consumer"
          "${CMAKE_CXX_COMPILER}")
set_tests_properties(Install.ConsumerBuildsAgainstInstalledCore PROPERTIES
  LABELS install TIMEOUT 300)

# cmake --install gives a station everything: find_package(mocap_refine
# COMPONENTS core client), the generated headers, the .proto files and the
# binaries; the station of docs/examples (shown in docs/service.md) builds
# against it and resumes on a second server when the first is killed.
if(MOCAP_BUILD_SERVICE)
  add_test(NAME Install.StationBuildsAgainstInstalledClientAndStreams
    COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/check_station.sh"
            "${PROJECT_BINARY_DIR}" "${PROJECT_SOURCE_DIR}/docs/examples"
            "${CMAKE_CXX_COMPILER}")
  set_tests_properties(Install.StationBuildsAgainstInstalledClientAndStreams PROPERTIES
    LABELS "install;service" TIMEOUT 600)
endif()
