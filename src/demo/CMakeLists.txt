vsds_add_library(demo
  SOURCES demo.cc demo_report.cc demo_results.cc
  DEPS vsds::common vsds::ingest vsds::identify vsds::observer vsds::observer_tuning
       vsds::synthesis vsds::config vsds::sim vsds::analysis vsds::bundle vsds::campaign)
target_compile_definitions(vsds_demo PRIVATE
  VSDS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
