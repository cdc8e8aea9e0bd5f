# The vsds CLI: thin. Each subcommand file parses options into a library Options struct, calls one
# library function and prints its report. No algorithm lives here.
file(GLOB vsds_cmd_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cc")
add_executable(vsds main.cc identify_flags.cc ${vsds_cmd_sources})
target_include_directories(vsds PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(vsds PRIVATE vsds::common CLI11::CLI11)
# The CLI links every stage library (vsds_add_library records them in VSDS_STAGE_TARGETS).
get_property(vsds_stage_targets GLOBAL PROPERTY VSDS_STAGE_TARGETS)
target_link_libraries(vsds PRIVATE ${vsds_stage_targets})
