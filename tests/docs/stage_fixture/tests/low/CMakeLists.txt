add_executable(low_test low_test.cc)
target_link_libraries(low_test PRIVATE fx::low)
