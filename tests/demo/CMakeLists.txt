vsds_add_test(demo_test SOURCES demo_test.cc DEPS vsds::demo TIMEOUT 900)
vsds_add_test(demo_results_test SOURCES demo_results_test.cc DEPS vsds::demo)
