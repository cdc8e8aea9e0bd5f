vsds_add_test(cli_test SOURCES cli_test.cc DEPS vsds::common)
