# mocap::wire: proto <-> core conversion and the absl -> gRPC status mapping.
add_library(mocap_wire STATIC
  session_config.cc session_config.h
  frame_conversion.cc frame_conversion.h
  status_conversion.cc status_conversion.h)
add_library(mocap::wire ALIAS mocap_wire)
set_target_properties(mocap_wire PROPERTIES EXPORT_NAME wire)
target_include_directories(mocap_wire PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:include/mocap>)
target_link_libraries(mocap_wire PUBLIC
  mocap::proto mocap::pipeline mocap::skeleton mocap::motion
  gRPC::grpc++ Eigen3::Eigen absl::status absl::statusor absl::strings)
mocap_set_warnings(mocap_wire)
install(TARGETS mocap_wire EXPORT mocap_clientTargets ARCHIVE DESTINATION lib)
install(FILES session_config.h frame_conversion.h status_conversion.h
  DESTINATION include/mocap/proto/wire)
