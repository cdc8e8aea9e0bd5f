vsds_add_test(synthesis_test SOURCES uie_lqg_test.cc synthesis_types_test.cc
              DEPS vsds::synthesis vsds::config)
vsds_add_test(synthesis_delay_test SOURCES input_delay_test.cc
              DEPS vsds::synthesis vsds::config vsds::control vsds::sim)
vsds_add_test(synthesis_restrain_test SOURCES restrain_test.cc
              DEPS vsds::synthesis vsds::analysis vsds::sim)
vsds_add_test(synthesis_rejection_test SOURCES rejection_test.cc
              DEPS vsds::synthesis vsds::config vsds::control vsds::sim)
vsds_add_test(synthesis_vsds_loop_test SOURCES vsds_loop_test.cc
              DEPS vsds::synthesis vsds::analysis vsds::sim vsds::config vsds::campaign
                   vsds::control vsds::observer)
