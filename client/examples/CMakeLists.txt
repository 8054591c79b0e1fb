# A short capture-station program that shows the client loop.
add_executable(mocap-station-example station.cc)
target_link_libraries(mocap-station-example PRIVATE mocap::client mocap::synth)
mocap_set_warnings(mocap-station-example)
