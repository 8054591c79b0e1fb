mocap_test(metrics_test
  SOURCES position_errors_test.cc bone_length_errors_test.cc angle_errors_test.cc alignment_test.cc
  DEPS mocap::metrics mocap::synth mocap::motion mocap::skeleton mocap::io)
