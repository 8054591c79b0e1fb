# mocap_core: the refinement library, free of gRPC and Protobuf.
# One folder, one library, one namespace; a folder may use only the folders
# listed before it. A missing folder fails the configure.
set(MOCAP_CORE_FOLDERS
  base
  skeleton
  motion
  synth
  io
  noise
  metrics
  filters
  optimise
  angles
  pipeline)
# tests/ mirrors these folders (tests/core/<folder>).
set(MOCAP_CORE_FOLDERS ${MOCAP_CORE_FOLDERS} PARENT_SCOPE)
foreach(folder ${MOCAP_CORE_FOLDERS})
  add_subdirectory(${folder})
endforeach()

# The umbrella target that users link: mocap::core.
get_property(core_libraries GLOBAL PROPERTY MOCAP_CORE_LIBRARIES)
add_library(mocap_core INTERFACE)
add_library(mocap::core ALIAS mocap_core)
set_target_properties(mocap_core PROPERTIES EXPORT_NAME core)
target_link_libraries(mocap_core INTERFACE ${core_libraries})
install(TARGETS mocap_core EXPORT mocap_coreTargets)

include(CMakePackageConfigHelpers)
set(config_dir lib/cmake/mocap_core)
install(EXPORT mocap_coreTargets NAMESPACE mocap:: DESTINATION ${config_dir})
configure_package_config_file(
  "${PROJECT_SOURCE_DIR}/cmake/mocap_coreConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/mocap_coreConfig.cmake"
  INSTALL_DESTINATION ${config_dir})
write_basic_package_version_file(
  "${PROJECT_BINARY_DIR}/mocap_coreConfigVersion.cmake"
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES
  "${PROJECT_BINARY_DIR}/mocap_coreConfig.cmake"
  "${PROJECT_BINARY_DIR}/mocap_coreConfigVersion.cmake"
  DESTINATION ${config_dir})
