mocap_test(synth_test SOURCES walk_test.cc DEPS mocap::synth mocap::motion mocap::skeleton)
