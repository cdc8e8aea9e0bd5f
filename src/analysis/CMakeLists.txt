vsds_add_library(analysis
  SOURCES flutter.cc flutter_json.cc lco.cc
  DEPS vsds::sim vsds::common Eigen3::Eigen)
