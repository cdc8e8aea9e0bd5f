# Benchmarks (Google Benchmark). Not part of CTest's pass/fail: timings live here, never in tests.
# Run them all with: cmake --build build --target bench
file(GLOB vsds_bench_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc")
add_custom_target(bench)
foreach(src ${vsds_bench_sources})
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  target_link_libraries(${name} PRIVATE benchmark::benchmark vsds_testing)
  get_property(vsds_stage_targets GLOBAL PROPERTY VSDS_STAGE_TARGETS)
  target_link_libraries(${name} PRIVATE ${vsds_stage_targets})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bench")
  add_custom_target(run_${name} COMMAND ${name} --benchmark_min_time=0.2 DEPENDS ${name})
  add_dependencies(bench run_${name})
endforeach()
