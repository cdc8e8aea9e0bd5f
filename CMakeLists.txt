cmake_minimum_required(VERSION 3.18)
project(vsds VERSION 0.1.0 LANGUAGES CXX)

# Build options. Warnings are always on; -Werror is for CI (bash build.sh sets it when CI=true) so that
# a user with a newer compiler is not blocked by a new warning.
option(VSDS_WERROR "Treat compiler warnings as errors" OFF)
option(VSDS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(VSDS_BUILD_BENCHMARKS "Build the Google Benchmark programs under tests/bench" ON)
# Checking builds (bash build.sh sanitize sets both, with clang, in build-sanitize/): every target
# compiled with AddressSanitizer + UndefinedBehaviorSanitizer (undefined behaviour aborts), and
# the libFuzzer targets of tests/fuzz (clang only; the libraries then carry coverage
# instrumentation for the fuzzer).
option(VSDS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VSDS_FUZZ "Build the libFuzzer targets under tests/fuzz (clang; implies VSDS_SANITIZE)" OFF)
set(VSDS_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH
    "Reference material (spec, benchmark datasets); tests that need it skip when it is absent")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(VsdsStageBoundaries)

# ---- Dependencies (all Debian 12 packages; build.sh lists them) ----
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.0 REQUIRED)
find_package(NLopt REQUIRED)
find_package(CHOLMOD REQUIRED)
find_package(nlohmann_json 3.9 REQUIRED)
find_package(CLI11 2.0 REQUIRED)
find_package(MATIO REQUIRED)
find_package(OpenSSL REQUIRED)  # SHA-256 content hashes of configs and models
find_package(ZLIB REQUIRED)     # CRC-32 of the rig UDP protocol
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)  # Boost.Math: chi-squared quantiles of the feedthrough test
find_package(LAPACK REQUIRED)
find_path(LAPACKE_INCLUDE_DIR lapacke.h)
find_library(LAPACKE_LIBRARY lapacke)
if(NOT LAPACKE_INCLUDE_DIR OR NOT LAPACKE_LIBRARY)
  message(FATAL_ERROR "LAPACKE not found (Debian package liblapacke-dev)")
endif()
add_library(vsds_lapacke INTERFACE)
target_include_directories(vsds_lapacke INTERFACE "${LAPACKE_INCLUDE_DIR}")
target_link_libraries(vsds_lapacke INTERFACE "${LAPACKE_LIBRARY}" LAPACK::LAPACK)
add_library(vsds::lapacke ALIAS vsds_lapacke)

# Comedi (DAQ cards) is optional: the backend is built when libcomedi-dev is installed.
find_path(COMEDI_INCLUDE_DIR comedilib.h)
find_library(COMEDI_LIBRARY comedi)
if(COMEDI_INCLUDE_DIR AND COMEDI_LIBRARY)
  set(VSDS_HAVE_COMEDI ON)
else()
  set(VSDS_HAVE_COMEDI OFF)
endif()

# Common compile settings, applied per target through this interface library (no global flags).
add_library(vsds_build_flags INTERFACE)
target_compile_features(vsds_build_flags INTERFACE cxx_std_17)
target_compile_options(vsds_build_flags INTERFACE -Wall -Wextra -Wpedantic -Wno-deprecated-copy)
if(VSDS_WERROR)
  target_compile_options(vsds_build_flags INTERFACE -Werror)
endif()
if(VSDS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "VSDS_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  set(VSDS_SANITIZE ON)
  target_compile_options(vsds_build_flags INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(VSDS_SANITIZE)
  set(vsds_sanitize_flags -fsanitize=address,undefined -fno-sanitize-recover=undefined
                          -fno-omit-frame-pointer)
  target_compile_options(vsds_build_flags INTERFACE ${vsds_sanitize_flags} -g1)
  target_link_options(vsds_build_flags INTERFACE ${vsds_sanitize_flags})
endif()
add_library(vsds::build_flags ALIAS vsds_build_flags)

# Helper: vsds_add_library(NAME SOURCES... DEPS ...) creates target vsds_NAME / alias vsds::NAME.
function(vsds_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(vsds_${name} STATIC ${ARG_SOURCES})
  add_library(vsds::${name} ALIAS vsds_${name})
  target_include_directories(vsds_${name} PUBLIC "${PROJECT_SOURCE_DIR}/src")
  target_link_libraries(vsds_${name} PUBLIC vsds::build_flags ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(vsds_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  set_property(GLOBAL APPEND PROPERTY VSDS_STAGE_TARGETS vsds::${name})
endfunction()

# Every pipeline stage is one folder under src/ with its own CMakeLists.txt defining vsds::<stage>.
file(GLOB vsds_stage_dirs LIST_DIRECTORIES true "${PROJECT_SOURCE_DIR}/src/*")
list(SORT vsds_stage_dirs)
foreach(dir ${vsds_stage_dirs})
  if(EXISTS "${dir}/CMakeLists.txt")
    add_subdirectory("${dir}")
  endif()
endforeach()

add_subdirectory(apps)

if(VSDS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# The Python module (python/; after enable_testing() so that its pytest suite registers).
add_subdirectory(python)

# An include that crosses the stage rules fails configuration (cmake/VsdsStageBoundaries.cmake), and
# so does a NEVER_LINK library on a stage's link line; the rules and the layout picture the README
# embeds are written into the build directory.
get_property(vsds_stage_targets GLOBAL PROPERTY VSDS_STAGE_TARGETS)
vsds_check_stage_boundaries(STAGES ${vsds_stage_targets} CONSUMER_DIRS apps python tests
  RULES "${CMAKE_BINARY_DIR}/stage_rules.cmake" GRAPH "${CMAKE_BINARY_DIR}/stage_graph.md"
  NEVER_LINK runtime=Ceres::ceres runtime=NLopt::nlopt runtime=vsds::sim runtime=vsds::analysis
             runtime=vsds::observer_tuning)
