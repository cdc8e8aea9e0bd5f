vsds_add_test(observer_tuning_test SOURCES observer_tuning_test.cc DEPS vsds::observer_tuning)
