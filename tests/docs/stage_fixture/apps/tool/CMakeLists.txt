add_executable(tool main.cc)
target_link_libraries(tool PRIVATE fx::top fx::other)
