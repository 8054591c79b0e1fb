# mocap_client: the library a capture station links (see refiner_client.h).
find_package(gRPC CONFIG REQUIRED)

add_library(mocap_client STATIC refiner_client.cc refiner_client.h
  resume_policy.cc resume_policy.h resuming_session.cc resuming_session.h
  async_session.cc async_session.h)
add_library(mocap::client ALIAS mocap_client)
set_target_properties(mocap_client PROPERTIES EXPORT_NAME client)
target_include_directories(mocap_client PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:include/mocap>)
target_link_libraries(mocap_client PUBLIC
  mocap::wire mocap::proto mocap::motion mocap::pipeline gRPC::grpc++
  absl::status absl::statusor absl::strings absl::synchronization)
mocap_set_warnings(mocap_client)

# find_package(mocap_refine CONFIG COMPONENTS client) gives mocap::client
# (with mocap::wire and mocap::proto); cmake/mocap_refineConfig.cmake.in.
install(TARGETS mocap_client EXPORT mocap_clientTargets ARCHIVE DESTINATION lib)
install(FILES refiner_client.h resume_policy.h resuming_session.h async_session.h
  DESTINATION include/mocap/client/lib)
