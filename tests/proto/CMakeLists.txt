mocap_test(wire_test
  SOURCES wire_test.cc
  DEPS mocap::wire
  LABELS service)
