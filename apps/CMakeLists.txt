add_subdirectory(vsds)
