include(GoogleTest)

# Shared test utilities: locating ../shared and the build's vsds binary, running the CLI, the
# spec's drive models.
add_library(vsds_testing STATIC testing/test_paths.cc testing/cli_runner.cc testing/drive_models.cc)
# The test programs' main (testing/test_main.cc: failed suite set-ups, temporary folders).
add_library(vsds_test_main OBJECT testing/test_main.cc)
target_link_libraries(vsds_test_main PRIVATE vsds_testing)
target_include_directories(vsds_testing PUBLIC "${PROJECT_SOURCE_DIR}/tests")
target_link_libraries(vsds_testing PUBLIC vsds::build_flags vsds::common GTest::gtest)
target_compile_definitions(vsds_testing PRIVATE
  VSDS_SHARED_DIR="${VSDS_SHARED_DIR}"
  VSDS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VSDS_TEST_TMP_DIR="${CMAKE_BINARY_DIR}/tmp"
  VSDS_BINARY="$<TARGET_FILE:vsds>")
add_dependencies(vsds_testing vsds)

# Test timeouts are set for the normal build; the sanitizer build (AddressSanitizer + UBSan at -O1,
# build.sh sanitize) runs the same tests several times slower and scales them by this factor.
set(VSDS_TEST_TIMEOUT_SCALE 1 CACHE STRING "Factor on every test's timeout (sanitizer builds)")
function(vsds_test_timeout out seconds)
  math(EXPR scaled "${seconds} * ${VSDS_TEST_TIMEOUT_SCALE}")
  set(${out} ${scaled} PARENT_SCOPE)
endfunction()

# vsds_add_test(NAME SOURCES... DEPS ...): one GoogleTest executable per stage, discovered by CTest.
function(vsds_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE vsds_test_main vsds_testing ${ARG_DEPS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/tests")
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  vsds_test_timeout(ARG_TIMEOUT ${ARG_TIMEOUT})
  # Labelled with the program's name unless given labels (ctest -L common_test: build.sh sanitize).
  if(NOT ARG_LABELS)
    set(ARG_LABELS ${name})
  endif()
  gtest_discover_tests(${name} WORKING_DIRECTORY "${CMAKE_BINARY_DIR}"
                       PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}"
                       DISCOVERY_TIMEOUT 60)
endfunction()

file(GLOB vsds_test_dirs LIST_DIRECTORIES true "${CMAKE_CURRENT_SOURCE_DIR}/*")
list(SORT vsds_test_dirs)
foreach(dir ${vsds_test_dirs})
  get_filename_component(leaf "${dir}" NAME)
  if(EXISTS "${dir}/CMakeLists.txt" AND NOT leaf STREQUAL "bench")
    add_subdirectory("${dir}")
  endif()
endforeach()

# Always a build directory (it returns early without VSDS_BUILD_BENCHMARKS, like tests/fuzz without
# VSDS_FUZZ), so the stage include rules treat tests/bench as its own scope in every configuration.
add_subdirectory(bench)
