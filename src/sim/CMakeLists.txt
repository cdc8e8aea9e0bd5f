vsds_add_library(sim
  SOURCES scenario.cc rig.cc chirp.cc end_stops.cc
  DEPS vsds::common Eigen3::Eigen)
# The committed default rig parameters (DefaultRigParameters()).
target_compile_definitions(vsds_sim PRIVATE
  VSDS_DEFAULT_RIG_PATH="${PROJECT_SOURCE_DIR}/data/rig/default.json")
