vsds_add_library(identify
  SOURCES subspace.cc model_structure.cc refine.cc validation.cc identify.cc
          mimo_refine.cc identify_mimo.cc
  DEPS vsds::common vsds::ingest Eigen3::Eigen Ceres::ceres)
