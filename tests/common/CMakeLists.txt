vsds_add_test(common_test SOURCES json_io_test.cc atomic_file_test.cc state_space_test.cc
              linear_systems_test.cc input_delay_test.cc text_test.cc concepts_json_test.cc
              isolated_test.cc state_space_header_test.cc
              DEPS vsds::common)
