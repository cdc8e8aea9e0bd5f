vsds_add_library(config
  SOURCES controller_config.cc discretization.cc
  DEPS vsds::common)
