vsds_add_test(runtime_test
  SOURCES spsc_ring_test.cc log_writer_test.cc safety_test.cc timing_test.cc udp_protocol_test.cc
          udp_rig_test.cc udp_auth_test.cc netft_test.cc fake_netft.cc loop_test.cc metrics_test.cc
          comedi_config_test.cc alloc_counter.cc
  DEPS vsds::runtime
  TIMEOUT 120)
# The runtime with the bundled sim/observer/control pieces (built once those stages are present).
if(VSDS_RUNTIME_BUNDLE)
  vsds_add_test(runtime_bundled_test
    SOURCES bundled_test.cc alloc_counter.cc
    DEPS vsds::runtime
    TIMEOUT 300)
endif()
