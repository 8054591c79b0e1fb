# mocap_loadtest: the load generator of `mocap-refine loadtest` (many
# simulated stations on client::AsyncSession against a local server), tested
# in process by tests/client/loadtest/.
add_library(mocap_loadtest STATIC
  load_config.cc load_config.h
  servers.cc servers.h
  replay.cc replay.h
  process_sample.cc process_sample.h
  event_loop.cc event_loop.h
  latency_stats.cc latency_stats.h
  load_result.cc load_result.h
  load_generator.cc load_generator.h)
add_library(mocap::loadtest ALIAS mocap_loadtest)
target_include_directories(mocap_loadtest PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(mocap_loadtest PUBLIC mocap::client mocap::core mocap::motion
  absl::status absl::statusor absl::strings absl::synchronization)
mocap_set_warnings(mocap_loadtest)
