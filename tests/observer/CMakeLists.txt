vsds_add_test(observer_test SOURCES observer_test.cc ../testing/alloc_counter.cc DEPS vsds::observer)
