# server/: mocap-refine-server. Everything but main.cc is a library so tests
# run the real service in-process. Without MOCAP_BUILD_SERVICE (the TSan
# configuration) only mocap_server_base, which needs no gRPC.
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)  # libcrypto: HMAC-SHA256 of checkpoints; libssl: the TLS listener check

# The transport pieces, free of gRPC calls and of the refiner: worker pool,
# stream flow control, the session table, tokens, logs, metrics, checkpoint bytes. Links the
# protobuf messages only (mocap::proto_messages, mocap::server_proto), not grpc++.
add_library(mocap_server_base STATIC
  checkpoint_state.cc checkpoint_state.h
  json_logger.cc json_logger.h
  server_metrics.cc server_metrics.h
  frame_rate_bound.cc frame_rate_bound.h
  session_handler.h
  session_memory_budget.cc session_memory_budget.h
  session_stream.cc session_stream.h
  session_table.cc session_table.h
  token_authenticator.cc token_authenticator.h
  worker_pool.cc worker_pool.h)
add_library(mocap::server_base ALIAS mocap_server_base)
target_include_directories(mocap_server_base PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(mocap_server_base PUBLIC
  mocap::proto_messages mocap::server_proto mocap::base mocap::io prometheus-cpp::core OpenSSL::Crypto
  absl::flat_hash_map absl::status absl::statusor absl::strings absl::str_format
  absl::synchronization absl::time)
mocap_set_warnings(mocap_server_base)

if(NOT MOCAP_BUILD_SERVICE)
  return()
endif()

find_package(gRPC CONFIG REQUIRED)

add_library(mocap_server STATIC
  completion_queue_server.cc completion_queue_server.h
  health_service.cc health_service.h
  listener_probe.cc listener_probe.h
  refiner_server.cc refiner_server.h
  refiner_service.cc refiner_service.h
  session.cc session.h)
add_library(mocap::server ALIAS mocap_server)
target_link_libraries(mocap_server PUBLIC
  mocap::server_base mocap::wire mocap::proto mocap::health_proto mocap::skeleton
  gRPC::grpc++ gRPC::grpc++_reflection prometheus-cpp::pull OpenSSL::SSL
  absl::flat_hash_map absl::span)
mocap_set_warnings(mocap_server)

add_executable(mocap-refine-server main.cc command_line.cc command_line.h)
target_link_libraries(mocap-refine-server PRIVATE mocap::server absl::flags absl::flags_parse
  absl::flags_usage absl::flags_reflection mocap::cli_flags)
mocap_set_warnings(mocap-refine-server)
install(TARGETS mocap-refine-server RUNTIME DESTINATION bin)
