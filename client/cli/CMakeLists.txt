# mocap-refine: one binary, one subcommand per *_command.cc, listed in main.cc.
add_library(mocap_cli_flags STATIC flags.cc flags.h)
add_library(mocap::cli_flags ALIAS mocap_cli_flags)
target_include_directories(mocap_cli_flags PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(mocap_cli_flags PUBLIC absl::status absl::statusor absl::strings)
mocap_set_warnings(mocap_cli_flags)

# The offline subcommands: evaluation, parameters, reports (no gRPC).
add_library(mocap_cli_offline STATIC
  evaluation.cc evaluation.h params.cc params.h
  report_html.cc report_html.h recording_flags.cc
  recording_flags.h refine_quality.cc refine_quality.h)
add_library(mocap::cli_offline ALIAS mocap_cli_offline)
target_include_directories(mocap_cli_offline PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(mocap_cli_offline PUBLIC mocap::core mocap::cli_flags)
mocap_set_warnings(mocap_cli_offline)

add_executable(mocap-refine main.cc convert_command.cc eval_command.cc tune_command.cc
  stream_command.cc streaming_flags.cc streaming_flags.h loadtest_command.cc refine_command.cc
  skeletons_command.cc)
target_link_libraries(mocap-refine PRIVATE mocap::cli_offline mocap::cli_flags mocap::core
  mocap::client mocap::loadtest)
mocap_set_warnings(mocap-refine)
install(TARGETS mocap-refine RUNTIME DESTINATION bin)
