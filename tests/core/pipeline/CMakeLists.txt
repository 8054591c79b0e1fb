mocap_test(pipeline_test SOURCES refiner_test.cc method_spec_test.cc batch_test.cc joint_placement_test.cc
  sensor_profile_test.cc
  DEPS mocap::pipeline mocap::synth mocap::noise mocap::metrics mocap::io)
mocap_test(refiner_checkpoint_test SOURCES refiner_checkpoint_test.cc frame_report_codec_test.cc
  DEPS mocap::pipeline mocap::synth mocap::noise)
mocap_test(offline_smoother_test SOURCES offline_smoother_test.cc
  DEPS mocap::pipeline mocap::synth mocap::noise)
# Replaces the C allocator to count allocations (skips under ASan/TSan).
mocap_test(refiner_no_malloc_test SOURCES refiner_no_malloc_test.cc
  DEPS mocap::pipeline mocap::synth mocap::noise)
