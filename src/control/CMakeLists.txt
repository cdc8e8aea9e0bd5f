# The real-time per-DOF controller: Eigen only (the runtime bundle links it; no Ceres, no NLopt).
vsds_add_library(control
  SOURCES dof_controller.cc controller_kind.cc
  DEPS vsds::common vsds::config)
