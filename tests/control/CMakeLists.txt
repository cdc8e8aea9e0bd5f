vsds_add_test(control_test SOURCES dof_controller_test.cc ../testing/alloc_counter.cc DEPS vsds::control vsds::synthesis)
