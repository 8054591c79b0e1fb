mocap_test(noise_test
  SOURCES awgn_test.cc dmocap_test.cc noise_model_test.cc
  DEPS mocap::noise mocap::synth mocap::motion mocap::skeleton)
