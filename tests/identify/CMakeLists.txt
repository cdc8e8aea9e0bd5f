vsds_add_test(identify_test SOURCES subspace_test.cc identify_test.cc cli_identify_test.cc robustness_test.cc
              validation_test.cc mimo_test.cc
              DEPS vsds::identify vsds::ingest)
vsds_add_test(identify_delay_test SOURCES input_delay_test.cc DEPS vsds::identify vsds::ingest)
vsds_add_test(identify_pe_test SOURCES prediction_error_test.cc DEPS vsds::identify vsds::ingest)
vsds_add_test(identify_feedthrough_test SOURCES feedthrough_test.cc DEPS vsds::identify vsds::ingest)
