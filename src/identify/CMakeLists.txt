vsds_add_library(identify
  SOURCES types.cc subspace.cc model_structure.cc refine.cc validation.cc pipeline.cc identify.cc
          mimo_refine.cc identify_mimo.cc feedthrough.cc report.cc report_json.cc prediction_error.cc
  DEPS vsds::common vsds::riccati vsds::ingest Eigen3::Eigen Ceres::ceres Boost::headers)
