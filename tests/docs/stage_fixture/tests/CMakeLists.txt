add_subdirectory(mid)
add_subdirectory(low)
add_subdirectory(other)
