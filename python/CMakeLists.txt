# The Python module `vsds` (pybind11 from Debian): build/python/vsds/ holds the package (__init__.py
# and the extension _vsds), importable with PYTHONPATH=build/python. Built when pybind11 and the
# Python headers are installed (build.sh installs them); the tests under python/tests run with
# pytest through CTest.
# Debian's interpreter (the one python3-numpy and python3-pytest belong to), not another python3
# that happens to come first in PATH.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development)
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND OR NOT Python3_FOUND)
  message(STATUS "vsds: pybind11 or the Python headers missing: the Python module is not built")
  return()
endif()

# A sanitized extension cannot be loaded by an uninstrumented interpreter (bash build.sh sanitize).
if(VSDS_SANITIZE)
  message(STATUS "vsds: sanitizer build: the Python module is not built")
  return()
endif()

set(vsds_python_dir "${CMAKE_BINARY_DIR}/python/vsds")
# NO_EXTRAS: no link-time optimization (minutes of serial LTRANS on two cores for no gain here).
pybind11_add_module(vsds_python MODULE NO_EXTRAS vsds_module.cc
                    "${PROJECT_SOURCE_DIR}/apps/vsds/identify_flags.cc")
target_include_directories(vsds_python PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(vsds_python PRIVATE vsds::build_flags vsds::common vsds::ingest
                      vsds::identify vsds::synthesis vsds::config vsds::observer
                      vsds::observer_tuning vsds::analysis vsds::sim vsds::bundle vsds::matfile
                      CLI11::CLI11)
set_target_properties(vsds_python PROPERTIES OUTPUT_NAME _vsds LIBRARY_OUTPUT_DIRECTORY
                      "${vsds_python_dir}")
# The pure-Python part of the package, copied next to the extension whenever it changes.
add_custom_command(OUTPUT "${vsds_python_dir}/__init__.py"
  COMMAND "${CMAKE_COMMAND}" -E copy "${CMAKE_CURRENT_SOURCE_DIR}/vsds/__init__.py"
          "${vsds_python_dir}/__init__.py"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/vsds/__init__.py")
add_custom_target(vsds_python_package ALL DEPENDS "${vsds_python_dir}/__init__.py")
add_dependencies(vsds_python vsds_python_package)
# `cmake --build build` (README) builds it with everything else.
set_target_properties(vsds_python PROPERTIES EXCLUDE_FROM_ALL FALSE)

if(TARGET python_bench)  # tests/bench/python_bench.cc times this module against the CLI
  add_dependencies(python_bench vsds_python)
endif()

if(VSDS_BUILD_TESTS)
  find_program(VSDS_PYTEST NAMES pytest-3 pytest)
  if(VSDS_PYTEST)
    add_test(NAME python.pytest
             COMMAND "${VSDS_PYTEST}" -q -p no:cacheprovider
                     "--basetemp=${CMAKE_BINARY_DIR}/tmp/python" "${CMAKE_CURRENT_SOURCE_DIR}/tests")
    set_tests_properties(python.pytest PROPERTIES
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;VSDS_BINARY=$<TARGET_FILE:vsds>;VSDS_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      TIMEOUT 900 LABELS python)
  else()
    message(STATUS "vsds: pytest not found: the Python tests are not registered")
  endif()
endif()
