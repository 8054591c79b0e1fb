# mocap-refine: one binary, one subcommand per *_command.cc, listed in main.cc.
add_library(mocap_cli_flags STATIC flags.cc flags.h)
add_library(mocap::cli_flags ALIAS mocap_cli_flags)
target_include_directories(mocap_cli_flags PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(mocap_cli_flags PUBLIC absl::status absl::statusor absl::strings)
mocap_set_warnings(mocap_cli_flags)

add_executable(mocap-refine main.cc)
target_link_libraries(mocap-refine PRIVATE mocap::cli_flags mocap::core)
mocap_set_warnings(mocap-refine)
