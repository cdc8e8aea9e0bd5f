configure_file(version.h.in "${CMAKE_CURRENT_BINARY_DIR}/generated/common/version.h" @ONLY)
vsds_add_library(common
  SOURCES error.cc text.cc read_file.cc atomic_file.cc json_io.cc log_metadata.cc state_space.cc
          state_space_json.cc linear_systems.cc hash.cc virtual_law.cc limits.cc meso_gains.cc concepts_json.cc
          isolated.cc
  DEPS Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS OpenSSL::Crypto)
target_include_directories(vsds_common PUBLIC "${CMAKE_CURRENT_BINARY_DIR}/generated")
# The committed data/ folder (DataFile(); $VSDS_DATA_DIR overrides it for a relocated tree).
target_compile_definitions(vsds_common PRIVATE VSDS_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
