mocap_core_library(pipeline
  SOURCES refiner.cc refiner_checkpoint.cc method_names.cc batch.cc
  HEADERS refiner.h batch.h refined_frame.h refiner_state.h
  DEPS mocap::filters mocap::optimise mocap::angles mocap::motion mocap::skeleton
       Eigen3::Eigen absl::status absl::statusor absl::strings)
