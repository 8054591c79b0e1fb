mocap_test(pipeline_test SOURCES refiner_test.cc batch_test.cc
  DEPS mocap::pipeline mocap::synth mocap::noise mocap::metrics mocap::io)
mocap_test(refiner_checkpoint_test SOURCES refiner_checkpoint_test.cc
  DEPS mocap::pipeline mocap::synth mocap::noise)
