# The mocap_refine package: find_package(mocap_refine CONFIG COMPONENTS core
# client). mocap_core keeps its own package (core/CMakeLists.txt); the client
# targets are exported here when the service is built.
include(CMakePackageConfigHelpers)
set(MOCAP_PROTO_INSTALL_DIR share/mocap_refine/proto)
set(mocap_refine_config_dir lib/cmake/mocap_refine)
if(TARGET mocap_client)
  install(EXPORT mocap_clientTargets NAMESPACE mocap:: DESTINATION ${mocap_refine_config_dir})
endif()
configure_package_config_file(
  "${PROJECT_SOURCE_DIR}/cmake/mocap_refineConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/mocap_refineConfig.cmake"
  INSTALL_DESTINATION ${mocap_refine_config_dir}
  PATH_VARS MOCAP_PROTO_INSTALL_DIR)
write_basic_package_version_file(
  "${PROJECT_BINARY_DIR}/mocap_refineConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES
  "${PROJECT_BINARY_DIR}/mocap_refineConfig.cmake"
  "${PROJECT_BINARY_DIR}/mocap_refineConfigVersion.cmake"
  DESTINATION ${mocap_refine_config_dir})
