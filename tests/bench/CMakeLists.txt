# Benchmarks (Google Benchmark). Not part of CTest's pass/fail: timings live here, never in tests.
# Run them all and write one table per stage into reports/bench/ (make_tables.py, which the READMEs
# link to or embed): cmake --build build --target bench (= bash build.sh bench). One program, without
# writing tables: cmake --build build --target run_<stage>_bench.
if(NOT VSDS_BUILD_BENCHMARKS)
  return()
endif()
find_package(benchmark REQUIRED)
file(GLOB vsds_bench_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc")
set(vsds_bench_programs "")
foreach(src ${vsds_bench_sources})
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_link_libraries(${name} PRIVATE benchmark::benchmark vsds_testing)
  get_property(vsds_stage_targets GLOBAL PROPERTY VSDS_STAGE_TARGETS)
  target_link_libraries(${name} PRIVATE ${vsds_stage_targets})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bench")
  add_custom_target(run_${name} COMMAND ${name} --benchmark_min_time=0.2 DEPENDS ${name})
  list(APPEND vsds_bench_programs ${name})
endforeach()
# python_bench spawns the CLI and the Python module (python/): it needs both built.
if(TARGET python_bench)
  target_compile_definitions(python_bench PRIVATE VSDS_BINARY="$<TARGET_FILE:vsds>"
                             VSDS_PYTHON_DIR="${CMAKE_BINARY_DIR}/python")
  add_dependencies(python_bench vsds)  # and vsds_python (python/CMakeLists.txt adds it)
endif()
add_custom_target(bench
  COMMAND /usr/bin/python3 "${CMAKE_CURRENT_SOURCE_DIR}/make_tables.py" --build-dir "${CMAKE_BINARY_DIR}"
  DEPENDS ${vsds_bench_programs}
  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
  USES_TERMINAL
  COMMENT "Benchmarks -> reports/bench/<stage>.md (tests/bench/make_tables.py)")
add_subdirectory(peers)
