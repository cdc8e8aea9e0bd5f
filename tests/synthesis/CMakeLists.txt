vsds_add_test(synthesis_test SOURCES riccati_test.cc uie_lqg_test.cc
              DEPS vsds::synthesis vsds::config)
