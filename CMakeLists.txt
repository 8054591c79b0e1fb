# mocap-refine: refines depth-sensor motion capture as it streams in.
#
# core/   -> mocap_core (Eigen + abseil only), installable with find_package(mocap_core)
# proto/  -> generated gRPC/protobuf code and proto <-> core conversion
# server/ -> mocap-refine-server
# client/ -> mocap_client library and the mocap-refine CLI
# tests/  -> GoogleTest suites run by ctest
cmake_minimum_required(VERSION 3.25)
project(mocap_refine VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MOCAP_WERROR "Treat compiler warnings as errors" OFF)
option(MOCAP_BUILD_TESTS "Build the GoogleTest suites" ON)
option(MOCAP_BUILD_SERVICE "Build the gRPC server and client (needs gRPC, Protobuf)" ON)
# The TSan stage (scripts/sanitizers tsan): no gRPC, but the protobuf messages
# and server/'s gRPC-free base (worker pool, session streams) with their tests.
option(MOCAP_BUILD_SERVER_BASE
  "Without MOCAP_BUILD_SERVICE: still build mocap_server_base and its tests (no gRPC)" OFF)
option(MOCAP_BUILD_BENCHMARKS "Build the Google Benchmark programs of bench/" ON)

find_program(MOCAP_CCACHE ccache)
if(MOCAP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${MOCAP_CCACHE}")
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(absl REQUIRED)

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(MocapHelpers)

add_subdirectory(core)
if(MOCAP_BUILD_SERVICE)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(client)
elseif(MOCAP_BUILD_SERVER_BASE)
  add_subdirectory(proto)   # the messages only
  add_subdirectory(server)  # mocap_server_base only
endif()

# cmake --install: find_package(mocap_refine COMPONENTS core client), the
# binaries in bin/ (cmake/MocapInstall.cmake).
include(MocapInstall)

if(MOCAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Google Benchmark programs (docs/benchmarks.md); not tests.
if(MOCAP_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
