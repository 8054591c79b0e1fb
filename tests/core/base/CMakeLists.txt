mocap_test(base_test SOURCES check_test.cc DEPS mocap::base)
