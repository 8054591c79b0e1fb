# The Refine stream's request builders of every server suite (messages only).
add_library(mocap_server_test_requests STATIC requests.cc requests.h)
target_include_directories(mocap_server_test_requests PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(mocap_server_test_requests PUBLIC mocap::proto_messages)
mocap_set_warnings(mocap_server_test_requests)

# The transport pieces (no refiner, no sockets, no gRPC): also built and run
# in the TSan stage (MOCAP_BUILD_SERVER_BASE). tsan_absl_sync.cc is empty
# unless built with -fsanitize=thread; there it makes Debian's uninstrumented
# absl::Mutex visible to TSan.
mocap_test(server_base_test
  SOURCES
    checkpoint_state_test.cc
    frame_rate_bound_test.cc
    json_logger_test.cc
    server_metrics_test.cc
    session_memory_budget_test.cc
    session_stream_test.cc
    session_table_test.cc
    token_authenticator_test.cc
    tsan_absl_sync.cc
    worker_pool_test.cc
  DEPS mocap::server_base mocap_server_test_requests ${CMAKE_DL_LIBS}
  LABELS service)

if(NOT MOCAP_BUILD_SERVICE)
  return()
endif()

# The real service in-process: probes, certificates, reference results.
add_library(mocap_server_test_support STATIC
  grpc_probe.cc grpc_probe.h
  test_certificates.cc test_certificates.h
  test_server.cc test_server.h)
target_link_libraries(mocap_server_test_support PUBLIC
  mocap_server_test_requests mocap::server mocap::client mocap::synth mocap::testing GTest::gmock)
mocap_set_warnings(mocap_server_test_support)

mocap_test(server_test
  SOURCES
    health_service_test.cc
    refiner_server_test.cc
    session_test.cc
  DEPS mocap_server_test_support
  LABELS service)

mocap_test(server_process_test
  SOURCES server_process_test.cc
  DEPS mocap_server_test_support
  LABELS service)
target_compile_definitions(server_process_test PRIVATE
  MOCAP_SERVER_BINARY="$<TARGET_FILE:mocap-refine-server>")
add_dependencies(server_process_test mocap-refine-server)

# Real server processes (server_process.h), for the *_process_test suites.
add_library(mocap_server_process_support STATIC server_process.cc server_process.h)
target_link_libraries(mocap_server_process_support PUBLIC mocap_server_test_support)
target_compile_definitions(mocap_server_process_support PRIVATE
  MOCAP_SERVER_BINARY="$<TARGET_FILE:mocap-refine-server>")
add_dependencies(mocap_server_process_support mocap-refine-server)
mocap_set_warnings(mocap_server_process_support)

# Failover with real processes: SIGKILL, restart, drain under live sessions.
mocap_test(failover_process_test
  SOURCES failover_process_test.cc
  DEPS mocap_server_test_support
  LABELS service)
target_compile_definitions(failover_process_test PRIVATE
  MOCAP_SERVER_BINARY="$<TARGET_FILE:mocap-refine-server>"
  MOCAP_CLI_BINARY="$<TARGET_FILE:mocap-refine>")
add_dependencies(failover_process_test mocap-refine-server mocap-refine)

# Faults with a real server process: killed and stalled clients, deadlines,
# a connection cut by a TCP proxy (tcp_proxy.h).
mocap_test(fault_process_test
  SOURCES fault_process_test.cc tcp_proxy.cc tcp_proxy.h
  DEPS mocap_server_process_support
  LABELS service)
target_compile_definitions(fault_process_test PRIVATE
  MOCAP_SERVER_BINARY="$<TARGET_FILE:mocap-refine-server>"
  MOCAP_CLI_BINARY="$<TARGET_FILE:mocap-refine>")
add_dependencies(fault_process_test mocap-refine-server mocap-refine)

# Hostile and broken clients against a real server process: absurd opens,
# huge strings, silent and cut streams, oversized checkpoints.
mocap_test(hostile_process_test
  SOURCES hostile_process_test.cc tcp_proxy.cc tcp_proxy.h
  DEPS mocap_server_process_support
  LABELS service)
target_compile_definitions(hostile_process_test PRIVATE
  MOCAP_SERVER_BINARY="$<TARGET_FILE:mocap-refine-server>"
  MOCAP_CLI_BINARY="$<TARGET_FILE:mocap-refine>")
add_dependencies(hostile_process_test mocap-refine-server mocap-refine)

# The completion-queue server as a process: no gRPC callback thread beside its own.
mocap_test(completion_queue_process_test
  SOURCES completion_queue_process_test.cc
  DEPS mocap_server_process_support
  LABELS service)
add_dependencies(completion_queue_process_test mocap-refine-server)

# The same suites once more on gRPC's callback API (the server runs on its
# completion queues by default; MOCAP_TEST_COMPLETION_QUEUE_THREADS=0 in
# test_server.h), named "callback_api/<suite>.<test>" (ctest -R
# "^callback_api/"): both of the server's gRPC APIs pass the same tests. Their files go to a folder of their own (test_server.h),
# so a suite and its cq/ copy may run at the same time.
foreach(suite server_test server_process_test failover_process_test fault_process_test
        hostile_process_test)
  gtest_discover_tests(${suite}
    TEST_PREFIX "callback_api/"
    WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
    PROPERTIES LABELS service
               ENVIRONMENT "MOCAP_TEST_COMPLETION_QUEUE_THREADS=0"
    DISCOVERY_TIMEOUT 60)
endforeach()

# The hostile tests' attacks at once against a running server, for
# scripts/attack_mix_benchmark (not a test: build/bin/mocap_attack_mix).
add_executable(mocap_attack_mix attack_mix.cc tcp_proxy.cc tcp_proxy.h)
target_link_libraries(mocap_attack_mix PRIVATE mocap_server_test_support)
mocap_set_warnings(mocap_attack_mix)

# Scale-out through a real L7 proxy: three replicas behind HAProxy (deploy/haproxy/haproxy.cfg,
# used as it is), `mocap-refine loadtest` through it, one replica SIGKILLed mid-run; every
# session resumes, no frame is lost. `ctest -L proxy` runs it alone; without haproxy it is
# skipped (exit 77, "SKIPPED: haproxy is not installed").
find_program(MOCAP_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(MOCAP_PYTHON3 python3)
if(MOCAP_PYTHON3)
  add_test(NAME proxy_failover_test
    COMMAND "${MOCAP_PYTHON3}" "${CMAKE_CURRENT_SOURCE_DIR}/proxy_failover_test.py"
            --server_binary "$<TARGET_FILE:mocap-refine-server>"
            --cli_binary "$<TARGET_FILE:mocap-refine>"
            --config "${PROJECT_SOURCE_DIR}/deploy/haproxy/haproxy.cfg")
  set_tests_properties(proxy_failover_test PROPERTIES
    LABELS "proxy;service" TIMEOUT 180 SKIP_RETURN_CODE 77)
endif()
