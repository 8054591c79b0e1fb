# proto/: the public API (mocap/refine/v1/*.proto) compiled to C++ as
# mocap_proto (alias mocap::proto), and proto/wire (mocap::wire), the one
# library that knows both the proto messages and the core types.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)

set(mocap_proto_files mocap/refine/v1/refiner.proto)
set(mocap_proto_out "${CMAKE_CURRENT_BINARY_DIR}/gen")
file(MAKE_DIRECTORY "${mocap_proto_out}")

add_library(mocap_proto STATIC ${mocap_proto_files})
add_library(mocap::proto ALIAS mocap_proto)
set_target_properties(mocap_proto PROPERTIES EXPORT_NAME proto)
protobuf_generate(TARGET mocap_proto LANGUAGE cpp
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}"
  PROTOC_OUT_DIR "${mocap_proto_out}")
protobuf_generate(TARGET mocap_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS "${CMAKE_CURRENT_SOURCE_DIR}"
  PROTOC_OUT_DIR "${mocap_proto_out}")
# Generated code: include as "mocap/refine/v1/refiner.pb.h"; no warnings flags
# of ours (protoc's output is not ours to fix).
target_include_directories(mocap_proto PUBLIC
  $<BUILD_INTERFACE:${mocap_proto_out}>
  $<INSTALL_INTERFACE:include/mocap>)
target_link_libraries(mocap_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)

# Installed for stations (find_package(mocap_refine COMPONENTS client)): the
# library, the generated headers beside the core ones, and the .proto files
# for other languages' generators.
install(TARGETS mocap_proto EXPORT mocap_clientTargets ARCHIVE DESTINATION lib)
install(DIRECTORY "${mocap_proto_out}/" DESTINATION include/mocap
  FILES_MATCHING PATTERN "*.h")
install(DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/mocap" DESTINATION share/mocap_refine/proto
  FILES_MATCHING PATTERN "*.proto")

add_subdirectory(wire)
