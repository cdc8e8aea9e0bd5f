vsds_add_test(config_test SOURCES controller_config_test.cc DEPS vsds::config)
