mocap_test(base_test SOURCES check_test.cc byte_codec_test.cc DEPS mocap::base Eigen3::Eigen)
