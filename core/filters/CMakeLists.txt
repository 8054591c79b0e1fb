# core/filters: per-joint KF, EKF, UKF and Tobit KF, the bank that runs them
# over frames, the RTS and fixed-lag smoothers, and the peer low-pass filters.
set(MOCAP_FILTERS_SOURCES
  constant_velocity_model.cc
  kalman_filter.cc
  extended_kalman_filter.cc
  unscented_kalman_filter.cc
  tobit_kalman_filter.cc
  noise_estimator.cc
  filter_bank.cc
  rts_smoother.cc
  fixed_lag_smoother.cc
  one_euro_filter.cc
  butterworth_filter.cc
  output_recording.cc)
# filter_state_codec.cc (checkpoint bytes of the states) is not in the list
# that the allocation test compiles again: it runs outside the frame loop.
mocap_core_library(filters
  SOURCES ${MOCAP_FILTERS_SOURCES} filter_state_codec.cc
  HEADERS
    constant_velocity_model.h
    kalman_filter.h
    extended_kalman_filter.h
    unscented_kalman_filter.h
    tobit_kalman_filter.h
    noise_estimator.h
    filter_bank.h
    rts_smoother.h
    fixed_lag_smoother.h
    one_euro_filter.h
    butterworth_filter.h
    output_recording.h
    filter_state_codec.h
  DEPS mocap::base mocap::motion Eigen3::Eigen absl::status absl::statusor absl::strings)
# The allocation test compiles these sources again with EIGEN_RUNTIME_NO_MALLOC.
list(TRANSFORM MOCAP_FILTERS_SOURCES PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/")
set(MOCAP_FILTERS_SOURCE_FILES ${MOCAP_FILTERS_SOURCES} CACHE INTERNAL
  "core/filters sources, for tests that rebuild them with other definitions")
