mocap_core_library(pipeline
  SOURCES refiner.cc refiner_checkpoint.cc frame_report_codec.cc method_spec.cc batch.cc
          offline_smoother.cc joint_placement.cc sensor_profile.cc
  HEADERS refiner.h method_spec.h batch.h offline_smoother.h refined_frame.h refiner_state.h
          frame_report_codec.h joint_placement.h sensor_profile.h
  DEPS mocap::base mocap::filters mocap::optimise mocap::angles mocap::motion mocap::skeleton
       Eigen3::Eigen absl::status absl::statusor absl::strings)
