vsds_add_library(synthesis
  SOURCES riccati.cc uie_lqg.cc design.cc
  DEPS vsds::common vsds::config vsds::control vsds::observer
  PRIVATE_DEPS vsds::lapacke)
