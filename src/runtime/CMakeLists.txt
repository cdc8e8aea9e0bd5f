# The real-time runtime: loop, safety supervisor, timing, logging, the backend interface and its
# registry, and the hardware backends (vsds UDP protocol client and server, ATI Net F/T RDT, Comedi
# when available). Links no simulator, no analysis, no observer tuning, neither Ceres nor NLopt:
# the bundled pieces that `vsds run` adds are in src/bundle.
set(runtime_sources
  backend_registry.cc encoder_cell.cc log_writer.cc mat_log_sink.cc loop.cc metrics.cc netft.cc safety.cc timing.cc
  udp_protocol.cc udp_rig.cc comedi_config.cc)
if(VSDS_HAVE_COMEDI)
  list(APPEND runtime_sources comedi_backend.cc)
endif()
vsds_add_library(runtime
  SOURCES ${runtime_sources}
  DEPS vsds::common Threads::Threads
  PRIVATE_DEPS ZLIB::ZLIB OpenSSL::Crypto vsds::matfile)
if(VSDS_HAVE_COMEDI)
  target_compile_definitions(vsds_runtime PUBLIC VSDS_HAVE_COMEDI=1)
  target_include_directories(vsds_runtime PRIVATE "${COMEDI_INCLUDE_DIR}")
  target_link_libraries(vsds_runtime PRIVATE "${COMEDI_LIBRARY}")
endif()
