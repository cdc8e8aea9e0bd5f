# The campaign tools: airspeed sweeps (`vsds sweep`: free-decay modal fits, LCO amplitudes, the
# onset speed) and the realized springs of a run log (`vsds fidelity`). Runs go through
# bundle::ExecuteRun; the modal fit is the identification stage's MIMO fit.
vsds_add_library(campaign
  SOURCES parallel.cc modal_fit.cc fidelity.cc sweep.cc friction.cc
  DEPS vsds::bundle vsds::synthesis vsds::identify vsds::analysis vsds::sim vsds::runtime vsds::common
       Threads::Threads)
