vsds_add_test(synthesis_test SOURCES riccati_test.cc uie_lqg_test.cc synthesis_types_test.cc
              DEPS vsds::synthesis vsds::config)
vsds_add_test(synthesis_delay_test SOURCES input_delay_test.cc
              DEPS vsds::synthesis vsds::config vsds::control vsds::sim)
