# The real-time per-DOF controller: Eigen only (the runtime links it; no Ceres, no NLopt).
vsds_add_library(control
  SOURCES dof_controller.cc
  DEPS vsds::common vsds::config)
