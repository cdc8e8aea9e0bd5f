# The live monitor (`vsds run --monitor`, `vsds set`, `vsds view`): an HTTP server (cpp-httplib,
# Debian's libcpp-httplib-dev: httplib.h and libcpp-httplib, built with OpenSSL, zlib and brotli
# support, whose defines every includer must share: they change the classes' layout) serving one
# page, the SSE stream and the operator's POST endpoints. It sees only the runtime's non-real-time
# side (the log writer's tap, the parameter slot's writer end).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
vsds_add_library(monitor
  SOURCES monitor.cc page.cc
  DEPS vsds::runtime vsds::ingest vsds::common PkgConfig::HTTPLIB
  PRIVATE_DEPS OpenSSL::Crypto Threads::Threads)
