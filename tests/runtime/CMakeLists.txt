# The runtime alone: no simulator, no observer, no controller linked (fake backends and doubles in
# doubles.h). Tests that need the bundled simulated rig live in tests/bundle.
vsds_add_test(runtime_test
  SOURCES spsc_ring_test.cc log_writer_test.cc safety_test.cc timing_test.cc udp_protocol_test.cc
          udp_rig_test.cc udp_auth_test.cc netft_test.cc fake_netft.cc loop_test.cc metrics_test.cc
          comedi_config_test.cc backend_registry_test.cc param_slot_test.cc encoder_cell_test.cc
          ../testing/alloc_counter.cc
  DEPS vsds::runtime
  TIMEOUT 120)
