vsds_add_test(control_test SOURCES dof_controller_test.cc DEPS vsds::control vsds::synthesis)
