# Public headers: uie_lqg.h, design.h, synthesis_report.h, rejection.h, restrain.h, friction.h,
# vsds_loop.h. The Riccati equations are solved by the riccati stage.
vsds_add_library(synthesis
  SOURCES uie_lqg.cc design.cc synthesis_report.cc restrain.cc vsds_loop.cc friction.cc
          rejection.cc
  DEPS vsds::common vsds::riccati vsds::config vsds::control vsds::observer vsds::analysis
       vsds::sim)
