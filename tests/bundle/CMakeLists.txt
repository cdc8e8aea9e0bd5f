# The runtime with the bundled pieces (simulated rig, MESO, UIE-LQG, ExecuteRun, the run summary).
vsds_add_test(bundle_test
  SOURCES bundle_test.cc run_summary_test.cc ../testing/alloc_counter.cc
  DEPS vsds::bundle vsds::synthesis
  TIMEOUT 300)

# Issue 20: the stop sequence above the flutter speed (start, duration, signal, faults).
vsds_add_test(stop_sequence_test
  SOURCES stop_sequence_test.cc
  DEPS vsds::bundle vsds::analysis
  TIMEOUT 300)
