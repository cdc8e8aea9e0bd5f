add_executable(mid_test mid_test.cc)
target_link_libraries(mid_test PRIVATE fx::mid)
