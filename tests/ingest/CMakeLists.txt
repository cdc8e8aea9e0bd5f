# The MATLAB fixtures (written with libmatio) are shared with tests/fuzz/make_mat_seeds.
add_library(vsds_mat_fixtures STATIC mat_fixtures.cc)
target_include_directories(vsds_mat_fixtures PUBLIC "${PROJECT_SOURCE_DIR}/tests")
target_link_libraries(vsds_mat_fixtures PUBLIC vsds::build_flags Eigen3::Eigen MATIO::matio)
vsds_add_test(ingest_test SOURCES ingest_test.cc DEPS vsds::ingest vsds_mat_fixtures MATIO::matio)
