# Checks of the layout and the documentation (issue 14); none builds or recomputes anything.

# The stage include rules on the current tree (the configure-time check, re-run so that an include
# added since the last configure still fails the suite).
add_test(NAME stage_include_rules
         COMMAND "${CMAKE_COMMAND}" "-DVSDS_STAGE_RULES=${CMAKE_BINARY_DIR}/stage_rules.cmake"
                 -P "${PROJECT_SOURCE_DIR}/cmake/VsdsStageBoundaries.cmake")
# The check itself rejects crossing includes and accepts the allowed ones (a throwaway project).
add_test(NAME stage_include_rules_fixture
         COMMAND "${CMAKE_COMMAND}" "-DMODULE=${PROJECT_SOURCE_DIR}/cmake/VsdsStageBoundaries.cmake"
                 "-DFIXTURE=${CMAKE_CURRENT_SOURCE_DIR}/stage_fixture"
                 "-DWORK=${CMAKE_BINARY_DIR}/tmp/stage_fixture"
                 -P "${CMAKE_CURRENT_SOURCE_DIR}/stage_boundaries_test.cmake")
set_tests_properties(stage_include_rules stage_include_rules_fixture PROPERTIES LABELS docs TIMEOUT 120)
