# Google Benchmark programs (docs/benchmarks.md): per-frame cost of each stage
# and method, bytes per session, and the helper of scripts/de_peer_benchmark
# (built only when Debian's libbenchmark-dev is installed); and the echo
# server that measures gRPC's own cost per frame.
# Sources by absolute path, so this file works both as a subdirectory and
# include()d from the top-level CMakeLists.txt.
set(_bench "${CMAKE_CURRENT_LIST_DIR}")

# gRPC's floor (docs/benchmarks.md, "gRPC's floor"): the Refiner service with
# no refinement, for `mocap-refine loadtest` to measure against. Needs only
# the service's libraries, not Google Benchmark.
if(TARGET mocap::wire)
  add_executable(mocap-echo-server ${_bench}/echo_server.cc)
  target_link_libraries(mocap-echo-server PRIVATE mocap::wire absl::flags absl::flags_parse
    absl::flags_usage absl::synchronization)
  mocap_set_warnings(mocap-echo-server)
endif()

find_package(benchmark QUIET)
if(NOT benchmark_FOUND)
  message(STATUS "bench/: Google Benchmark not found, benchmarks not built")
  return()
endif()

add_library(mocap_bench_support STATIC ${_bench}/bench_data.cc ${_bench}/bench_data.h ${_bench}/counting_allocator.cc
  ${_bench}/counting_allocator.h)
target_include_directories(mocap_bench_support PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(mocap_bench_support PUBLIC mocap::core)
mocap_set_warnings(mocap_bench_support)

# Core stages and methods (no gRPC).
add_executable(mocap_core_bench ${_bench}/core_bench.cc)
target_link_libraries(mocap_core_bench PRIVATE mocap_bench_support benchmark::benchmark)
mocap_set_warnings(mocap_core_bench)

# The objective and our DE timing that scripts/de_peer_benchmark compares
# with scipy's differential_evolution.
add_executable(mocap_de_peer ${_bench}/de_peer.cc)
target_link_libraries(mocap_de_peer PRIVATE mocap_bench_support)
mocap_set_warnings(mocap_de_peer)

if(TARGET mocap::wire)
  add_executable(mocap_wire_bench ${_bench}/wire_bench.cc)
  target_link_libraries(mocap_wire_bench PRIVATE mocap_bench_support mocap::wire
    benchmark::benchmark)
  mocap_set_warnings(mocap_wire_bench)
endif()
