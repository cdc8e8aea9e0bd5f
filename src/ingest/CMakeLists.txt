vsds_add_library(ingest SOURCES log.cc DEPS vsds::common Eigen3::Eigen PRIVATE_DEPS MATIO::matio)
