add_executable(other_test other_test.cc)
target_link_libraries(other_test PRIVATE fx::other)
