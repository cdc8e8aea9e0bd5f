# A tiny project with the shape of vsds (src/<stage>/ libraries, apps/, tests/) for the stage
# boundary test (tests/docs/stage_boundaries_test.cmake). Stages: low <- mid <- top, low <- other.
cmake_minimum_required(VERSION 3.18)
project(stage_fixture LANGUAGES CXX)
include("${VSDS_MODULE}")
function(fixture_stage name)
  cmake_parse_arguments(ARG "" "" "DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(fx_${name} STATIC "${PROJECT_SOURCE_DIR}/src/${name}/${name}.cc")
  add_library(fx::${name} ALIAS fx_${name})
  target_link_libraries(fx_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_property(GLOBAL APPEND PROPERTY FX_STAGES fx::${name})
endfunction()
add_subdirectory(src/low)
add_subdirectory(src/mid)
add_subdirectory(src/top)
add_subdirectory(src/other)
add_subdirectory(apps/tool)
add_subdirectory(tests)
get_property(stages GLOBAL PROPERTY FX_STAGES)
vsds_check_stage_boundaries(STAGES ${stages} CONSUMER_DIRS apps tests
  RULES "${CMAKE_BINARY_DIR}/stage_rules.cmake" GRAPH "${CMAKE_BINARY_DIR}/stage_graph.md"
  NEVER_LINK ${FIXTURE_NEVER_LINK})
