mocap_test(motion_test SOURCES motion_test.cc DEPS mocap::motion mocap::skeleton)
