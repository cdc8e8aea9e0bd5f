vsds_add_library(sim
  SOURCES scenario.cc rig.cc chirp.cc end_stops.cc
  DEPS vsds::common Eigen3::Eigen)
