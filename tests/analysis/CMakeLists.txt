vsds_add_test(analysis_test SOURCES flutter_test.cc flutter_json_test.cc lco_test.cc
              DEPS vsds::analysis vsds::sim)
