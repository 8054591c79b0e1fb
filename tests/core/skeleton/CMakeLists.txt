mocap_test(skeleton_test SOURCES skeleton_test.cc builtin_test.cc DEPS mocap::skeleton)
