vsds_add_test(observer_tuning_test SOURCES observer_tuning_test.cc DEPS vsds::observer_tuning)
# Issue 14: the observers' comparison JSON, its writer and its reader.
vsds_add_test(observer_tuning_json_test SOURCES evaluation_json_test.cc DEPS vsds::observer_tuning)
# Issue 15: scoring and tuning the velocity through the runtime loop's gain correction.
vsds_add_test(observer_tuning_correction_test SOURCES velocity_correction_test.cc
  DEPS vsds::observer_tuning)
