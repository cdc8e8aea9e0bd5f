vsds_add_test(matfile_test SOURCES matfile_test.cc
              DEPS vsds::matfile vsds::ingest vsds::runtime vsds::common MATIO::matio)

# Octave (test-only, never a runtime dependency; build.sh installs it for `bash build.sh test`)
# loads every kind of MAT file vsds writes and its values equal their CSV/JSON counterparts
# exactly. Skipped (exit 77) when octave is not installed.
add_test(NAME matfile.octave_reads_vsds_mat_files
         COMMAND /usr/bin/python3 "${CMAKE_CURRENT_SOURCE_DIR}/octave_mat_test.py"
                 --vsds "$<TARGET_FILE:vsds>" --source "${PROJECT_SOURCE_DIR}"
                 --work "${CMAKE_BINARY_DIR}/tmp/octave_mat_test")
vsds_test_timeout(octave_timeout 300)
set_tests_properties(matfile.octave_reads_vsds_mat_files PROPERTIES
                     SKIP_RETURN_CODE 77 TIMEOUT ${octave_timeout} LABELS matfile)
