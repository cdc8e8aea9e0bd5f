# The bundle behind `vsds run` and `vsds rig-server`: the simulated and ideal-spring rigs as
# runtime backends, MESO and UIE-LQG behind the runtime's control-law interfaces, the backend list,
# the typed run summary and ExecuteRun. The runtime itself (src/runtime) links none of these.
vsds_add_library(bundle
  SOURCES sim_backend.cc ideal_backend.cc backends.cc run_summary.cc run.cc
  DEPS vsds::runtime vsds::sim vsds::analysis vsds::observer vsds::config vsds::control)
