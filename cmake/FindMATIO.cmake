# Finds libmatio (Debian: libmatio-dev) through pkg-config and defines MATIO::matio.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO_PC REQUIRED IMPORTED_TARGET matio)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(MATIO REQUIRED_VARS MATIO_PC_FOUND)
if(MATIO_FOUND AND NOT TARGET MATIO::matio)
  add_library(MATIO::matio INTERFACE IMPORTED)
  target_link_libraries(MATIO::matio INTERFACE PkgConfig::MATIO_PC)
endif()
