# MATLAB/Octave MAT files written by vsds (v5 and v7.3 through libmatio): logs as named column
# vectors with units and metadata, vsds JSON files (models, controller configs) as structs.
vsds_add_library(matfile
  SOURCES mat_writer.cc export.cc
  DEPS vsds::common vsds::config
  PRIVATE_DEPS MATIO::matio)
