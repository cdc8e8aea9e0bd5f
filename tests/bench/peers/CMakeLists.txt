# Side-by-side comparison of vsds with Octave (control package, SLICOT) and SciPy (issue 9).
# Benchmark peers only: nothing in vsds or its test suite depends on them, and CTest never runs this.
#   cmake --build build --target peers      (writes reports/benchmarks.md)

# In-process timings of the vsds libraries, built once the stages it calls exist (see the .cc file).
set(vsds_peers_deps vsds)
if(TARGET vsds_synthesis)
  add_executable(vsds_peers_timer vsds_peers_timer.cc)
  target_link_libraries(vsds_peers_timer PRIVATE vsds::synthesis nlohmann_json::nlohmann_json)
  # The runtime-step timing needs the controller (config + control) and the MESO (observer).
  if(TARGET vsds_config AND TARGET vsds_control AND TARGET vsds_observer)
    target_link_libraries(vsds_peers_timer PRIVATE vsds::config vsds::control vsds::observer)
    target_compile_definitions(vsds_peers_timer PRIVATE VSDS_PEERS_HAVE_STEP=1)
  else()
    target_compile_definitions(vsds_peers_timer PRIVATE VSDS_PEERS_HAVE_STEP=0)
  endif()
  # The identification timing needs the identify and ingest stages.
  if(TARGET vsds_identify AND TARGET vsds_ingest)
    target_link_libraries(vsds_peers_timer PRIVATE vsds::identify vsds::ingest)
    target_compile_definitions(vsds_peers_timer PRIVATE VSDS_PEERS_HAVE_IDENT=1)
  else()
    target_compile_definitions(vsds_peers_timer PRIVATE VSDS_PEERS_HAVE_IDENT=0)
  endif()
  set_target_properties(vsds_peers_timer PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bench")
  list(APPEND vsds_peers_deps vsds_peers_timer)
endif()

# The runtime stage's own step benchmark is quoted in the report when it exists.
if(TARGET runtime_bench)
  list(APPEND vsds_peers_deps runtime_bench)
endif()

add_custom_target(peers
  COMMAND /usr/bin/python3 "${CMAKE_CURRENT_SOURCE_DIR}/run_peers.py" --build-dir "${CMAKE_BINARY_DIR}"
  DEPENDS ${vsds_peers_deps}
  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
  USES_TERMINAL
  COMMENT "vsds vs Octave (control/SLICOT) and SciPy on identical inputs -> reports/benchmarks.md")
