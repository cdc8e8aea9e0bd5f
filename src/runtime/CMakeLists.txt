# The bundled real-time runtime: loop, safety supervisor, timing, logging, rig backends (sim, ideal,
# vsds UDP protocol client and server, ATI Net F/T RDT, Comedi when available), run summary.
# Links neither Ceres nor NLopt.
set(runtime_sources
  control_law.cc log_writer.cc loop.cc metrics.cc netft.cc safety.cc timing.cc udp_protocol.cc
  udp_rig.cc comedi_config.cc)
set(runtime_deps vsds::common Threads::Threads)
# The bundle (simulated rig, MESO, UIE-LQG, `vsds run`) needs the sim, analysis, observer, config
# and control stages; it is built whenever they are in the tree (they are on main).
set(VSDS_RUNTIME_BUNDLE ON)
foreach(stage sim analysis observer config control)
  if(NOT EXISTS "${PROJECT_SOURCE_DIR}/src/${stage}/CMakeLists.txt")
    set(VSDS_RUNTIME_BUNDLE OFF)
  endif()
endforeach()
set(VSDS_RUNTIME_BUNDLE ${VSDS_RUNTIME_BUNDLE} PARENT_SCOPE)
if(VSDS_RUNTIME_BUNDLE)
  list(APPEND runtime_sources bundled.cc run.cc)
  list(APPEND runtime_deps vsds::sim vsds::analysis vsds::observer vsds::config vsds::control)
endif()
if(VSDS_HAVE_COMEDI)
  list(APPEND runtime_sources comedi_backend.cc)
endif()
vsds_add_library(runtime
  SOURCES ${runtime_sources}
  DEPS ${runtime_deps}
  PRIVATE_DEPS ZLIB::ZLIB OpenSSL::Crypto)
if(VSDS_RUNTIME_BUNDLE)
  target_compile_definitions(vsds_runtime PUBLIC VSDS_RUNTIME_BUNDLE=1)
endif()
if(VSDS_HAVE_COMEDI)
  target_compile_definitions(vsds_runtime PUBLIC VSDS_HAVE_COMEDI=1)
  target_include_directories(vsds_runtime PRIVATE "${COMEDI_INCLUDE_DIR}")
  target_link_libraries(vsds_runtime PRIVATE "${COMEDI_LIBRARY}")
endif()
