vsds_add_library(config
  SOURCES controller_config.cc
  DEPS vsds::common)
