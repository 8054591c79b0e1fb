mocap_test(pipeline_test SOURCES refiner_test.cc batch_test.cc
  DEPS mocap::pipeline mocap::synth mocap::noise mocap::metrics)
