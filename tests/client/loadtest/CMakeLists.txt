# client/loadtest/: the load generator against the real server in process.
mocap_test(load_generator_test
  SOURCES load_generator_test.cc
  DEPS mocap::loadtest mocap::io mocap::synth mocap_server_test_support
  LABELS service)
