# MATLAB/Octave MAT files written by vsds (v5 and v7.3 through libmatio): logs as named column
# vectors with units and metadata, vsds JSON documents (models, controller configs) as structs.
# Links common only, so that the runtime can write its run logs with it.
vsds_add_library(matfile SOURCES mat_writer.cc DEPS vsds::common PRIVATE_DEPS MATIO::matio)
