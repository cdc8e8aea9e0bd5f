# libFuzzer targets, one per parser (README.md here). Built only with -DVSDS_FUZZ=ON and clang,
# which `bash build.sh sanitize` configures in build-sanitize/ together with AddressSanitizer and
# UBSan. Each target has a committed seed corpus in corpus/<target>/; CTest runs each corpus once
# (test "fuzz.<target>"), build.sh sanitize adds a bounded time of new inputs.
if(NOT VSDS_FUZZ)
  return()
endif()

add_library(vsds_fuzz_util STATIC fuzz_util.cc)
target_include_directories(vsds_fuzz_util PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(vsds_fuzz_util PUBLIC vsds::build_flags vsds::common)

set(VSDS_FUZZ_TARGETS "" CACHE INTERNAL "")
function(vsds_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;DEFINITIONS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE vsds_fuzz_util ${ARG_DEPS})
  target_compile_definitions(${name} PRIVATE ${ARG_DEFINITIONS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fuzz")
  # -runs=0: execute every corpus file once, no new inputs (those are build.sh sanitize's).
  add_test(NAME fuzz.${name}
           COMMAND ${name} -runs=0 -rss_limit_mb=2048 -timeout=30
                   "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}")
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  set(VSDS_FUZZ_TARGETS ${VSDS_FUZZ_TARGETS} ${name} CACHE INTERNAL "")
endfunction()

vsds_add_fuzzer(fuzz_text_log SOURCES fuzz_text_log.cc DEPS vsds::ingest)
vsds_add_fuzzer(fuzz_mat_log SOURCES fuzz_mat_log.cc DEPS vsds::ingest)
foreach(kind config design model scenario rig meso riccati)
  vsds_add_fuzzer(fuzz_json_${kind} SOURCES fuzz_json.cc
                  DEPS vsds::common vsds::config vsds::synthesis vsds::sim vsds::observer
                  DEFINITIONS VSDS_FUZZ_JSON_KIND=${kind})
endforeach()
vsds_add_fuzzer(fuzz_udp_datagram SOURCES fuzz_udp_datagram.cc DEPS vsds::runtime ZLIB::ZLIB)
vsds_add_fuzzer(fuzz_netft SOURCES fuzz_netft.cc DEPS vsds::runtime)

# The list build.sh sanitize runs with new inputs.
file(WRITE "${CMAKE_BINARY_DIR}/fuzz/targets.txt" "")
foreach(t ${VSDS_FUZZ_TARGETS})
  file(APPEND "${CMAKE_BINARY_DIR}/fuzz/targets.txt" "${t}\n")
endforeach()

# Regenerates the binary seeds (not a test; README.md says when to run it).
add_executable(make_seeds make_seeds.cc)
target_link_libraries(make_seeds PRIVATE vsds_mat_fixtures vsds::runtime)
set_target_properties(make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fuzz")
