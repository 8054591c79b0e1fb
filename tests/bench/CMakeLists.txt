# bench/'s echo server as a process, driven by `mocap-refine loadtest`.
mocap_test(echo_server_test
  SOURCES echo_server_test.cc
  DEPS mocap_server_process_support
  LABELS service)
target_compile_definitions(echo_server_test PRIVATE
  MOCAP_CLI_BINARY="$<TARGET_FILE:mocap-refine>"
  MOCAP_ECHO_SERVER_BINARY="$<TARGET_FILE:mocap-echo-server>")
add_dependencies(echo_server_test mocap-refine mocap-echo-server)
