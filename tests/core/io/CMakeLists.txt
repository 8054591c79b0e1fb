mocap_test(io_test
  SOURCES
    asf_amc_reader_test.cc
    azure_kinect_json_reader_test.cc
    bvh_reader_test.cc
    csv_test.cc
    fixed_format_test.cc
    json_string_test.cc
    kinect_tsv_reader_test.cc
    median_rate_test.cc
    mot_writer_test.cc
    recording_spec_test.cc
    text_file_test.cc
    trc_reader_test.cc
    trc_writer_test.cc
  DEPS mocap::io)
