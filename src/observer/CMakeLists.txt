# Real-time velocity observers (MESO and its baselines) and the vsds.meso/1 file. The runtime links
# this library, so it must not depend on NLopt or Ceres (the tuner lives in src/observer_tuning).
vsds_add_library(observer
  SOURCES meso.cc filtered_derivative.cc meso_file.cc
  DEPS vsds::common Eigen3::Eigen)
