vsds_add_test(sim_test SOURCES scenario_test.cc rig_test.cc chirp_test.cc end_stops_test.cc
  ../testing/alloc_counter.cc DEPS vsds::sim)
vsds_add_test(sim_delay_test SOURCES input_delay_test.cc DEPS vsds::sim)
