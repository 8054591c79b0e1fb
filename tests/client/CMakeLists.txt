mocap_test(client_test
  SOURCES refiner_client_test.cc
  DEPS mocap::client mocap_server_test_support
  LABELS service)

mocap_test(async_session_test
  SOURCES async_session_test.cc
  DEPS mocap::client mocap_server_test_support
  LABELS service)

mocap_test(stream_command_test
  SOURCES stream_command_test.cc
  DEPS mocap_server_test_support
  LABELS service)
target_compile_definitions(stream_command_test PRIVATE
  MOCAP_CLI_BINARY="$<TARGET_FILE:mocap-refine>")
add_dependencies(stream_command_test mocap-refine)

mocap_test(loadtest_command_test
  SOURCES loadtest_test.cc
  DEPS mocap_server_test_support
  LABELS service)
target_compile_definitions(loadtest_command_test PRIVATE
  MOCAP_CLI_BINARY="$<TARGET_FILE:mocap-refine>")
add_dependencies(loadtest_command_test mocap-refine)

mocap_test(resuming_session_test
  SOURCES resuming_session_test.cc
  DEPS mocap::client mocap_server_test_support
  LABELS service)

mocap_test(offline_commands_test
  SOURCES offline_commands_test.cc
  DEPS mocap::io)
target_compile_definitions(offline_commands_test PRIVATE
  MOCAP_CLI_BINARY="$<TARGET_FILE:mocap-refine>")
add_dependencies(offline_commands_test mocap-refine)

# Both binaries' command lines: --help, ports, an unreachable server, typos.
mocap_test(command_line_test
  SOURCES command_line_test.cc
  DEPS mocap_server_test_support
  LABELS service)
target_compile_definitions(command_line_test PRIVATE
  MOCAP_CLI_BINARY="$<TARGET_FILE:mocap-refine>"
  MOCAP_SERVER_BINARY="$<TARGET_FILE:mocap-refine-server>")
add_dependencies(command_line_test mocap-refine mocap-refine-server)

mocap_test(refine_command_test
  SOURCES refine_command_test.cc
  DEPS mocap::io mocap::pipeline)
target_compile_definitions(refine_command_test PRIVATE
  MOCAP_CLI_BINARY="$<TARGET_FILE:mocap-refine>")
add_dependencies(refine_command_test mocap-refine)

# Renders the HTML reports in headless Chromium; skipped where it is absent.
mocap_test(report_browser_test
  SOURCES report_browser_test.cc
  LABELS browser)
target_compile_definitions(report_browser_test PRIVATE
  MOCAP_CLI_BINARY="$<TARGET_FILE:mocap-refine>")
add_dependencies(report_browser_test mocap-refine)

# --params files (client/cli/params.h), no binary.
mocap_test(params_test
  SOURCES params_test.cc
  DEPS mocap::cli_offline)

# The resume policy of ResumingSession and the load generator (no sockets).
mocap_test(resume_policy_test
  SOURCES resume_policy_test.cc
  DEPS mocap::client)

# The load generator in process (client/loadtest/).
add_subdirectory(loadtest)
