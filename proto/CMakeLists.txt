# proto/: the public API (mocap/refine/v1/*.proto) compiled to C++ in two
# targets, the server's own checkpoint message in a third, and proto/wire
# (mocap::wire), the one library that knows both the proto messages and the
# core types:
#   mocap_proto_messages (mocap::proto_messages)  the messages (protobuf only, no gRPC):
#                                                 what server_base and its tests need,
#                                                 built in the TSan stage too
#   mocap_proto (mocap::proto)                    the gRPC service code (grpc++), with the
#                                                 messages
#   mocap_server_proto (mocap::server_proto)      mocap/refine/server/checkpoint_state.proto,
#                                                 the checkpoint envelope's fields: internal,
#                                                 not installed, built in the TSan stage too
#   mocap_health_proto (mocap::health_proto)      mocap/refine/server/health.proto,
#                                                 grpc.health.v1 for the completion-queue
#                                                 server: internal, not installed
# Without MOCAP_BUILD_SERVICE (the TSan configuration) only the messages are
# built.
find_package(Protobuf REQUIRED)

set(mocap_proto_files mocap/refine/v1/refiner.proto)
set(mocap_proto_out "${CMAKE_CURRENT_BINARY_DIR}/gen")
file(MAKE_DIRECTORY "${mocap_proto_out}")

add_library(mocap_proto_messages STATIC ${mocap_proto_files})
add_library(mocap::proto_messages ALIAS mocap_proto_messages)
set_target_properties(mocap_proto_messages PROPERTIES EXPORT_NAME proto_messages)
protobuf_generate(TARGET mocap_proto_messages LANGUAGE cpp
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}"
  PROTOC_OUT_DIR "${mocap_proto_out}")
# Generated code: include as "mocap/refine/v1/refiner.pb.h"; no warnings flags
# of ours (protoc's output is not ours to fix).
target_include_directories(mocap_proto_messages PUBLIC
  $<BUILD_INTERFACE:${mocap_proto_out}>
  $<INSTALL_INTERFACE:include/mocap>)
target_link_libraries(mocap_proto_messages PUBLIC protobuf::libprotobuf)

# The server's own checkpoint fields (mocap/refine/server/*.proto): not the
# public API, so generated into a folder of their own and never installed.
# Include as "mocap/refine/server/checkpoint_state.pb.h".
set(mocap_server_proto_files mocap/refine/server/checkpoint_state.proto)
set(mocap_server_proto_out "${CMAKE_CURRENT_BINARY_DIR}/gen-server")
file(MAKE_DIRECTORY "${mocap_server_proto_out}")
add_library(mocap_server_proto STATIC ${mocap_server_proto_files})
add_library(mocap::server_proto ALIAS mocap_server_proto)
protobuf_generate(TARGET mocap_server_proto LANGUAGE cpp
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}"
  PROTOC_OUT_DIR "${mocap_server_proto_out}")
target_include_directories(mocap_server_proto PUBLIC "${mocap_server_proto_out}")
target_link_libraries(mocap_server_proto PUBLIC protobuf::libprotobuf)

if(NOT MOCAP_BUILD_SERVICE)
  return()
endif()

find_package(gRPC CONFIG REQUIRED)
add_library(mocap_proto STATIC)
add_library(mocap::proto ALIAS mocap_proto)
set_target_properties(mocap_proto PROPERTIES EXPORT_NAME proto)
protobuf_generate(TARGET mocap_proto LANGUAGE grpc
  PROTOS ${mocap_proto_files}
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}"
  PROTOC_OUT_DIR "${mocap_proto_out}")
# refiner.grpc.pb.h includes refiner.pb.h: build the messages first.
add_dependencies(mocap_proto mocap_proto_messages)
target_link_libraries(mocap_proto PUBLIC mocap::proto_messages gRPC::grpc++)

# grpc.health.v1 for the completion-queue server (server/health_service.h):
# messages and service code, internal like the checkpoint fields. Include as
# "mocap/refine/server/health.grpc.pb.h".
set(mocap_health_proto_files mocap/refine/server/health.proto)
add_library(mocap_health_proto STATIC ${mocap_health_proto_files})
add_library(mocap::health_proto ALIAS mocap_health_proto)
protobuf_generate(TARGET mocap_health_proto LANGUAGE cpp
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}"
  PROTOC_OUT_DIR "${mocap_server_proto_out}")
protobuf_generate(TARGET mocap_health_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}"
  PROTOC_OUT_DIR "${mocap_server_proto_out}")
target_include_directories(mocap_health_proto PUBLIC "${mocap_server_proto_out}")
target_link_libraries(mocap_health_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)

# Installed for stations (find_package(mocap_refine COMPONENTS client)): the
# libraries, the generated headers beside the core ones, and the .proto files
# for other languages' generators.
install(TARGETS mocap_proto_messages mocap_proto EXPORT mocap_clientTargets
  ARCHIVE DESTINATION lib)
install(DIRECTORY "${mocap_proto_out}/" DESTINATION include/mocap
  FILES_MATCHING PATTERN "*.h")
install(DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/mocap" DESTINATION share/mocap_refine/proto
  FILES_MATCHING PATTERN "*.proto" PATTERN "server" EXCLUDE)

add_subdirectory(wire)
