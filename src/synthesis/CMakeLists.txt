vsds_add_library(synthesis
  SOURCES riccati.cc
  DEPS vsds::common
  PRIVATE_DEPS vsds::lapacke)
