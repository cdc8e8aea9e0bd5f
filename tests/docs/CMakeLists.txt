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

# The READMEs: embedded generated blocks equal their files (the layout picture above included),
# links resolve, the demo and benchmark tables are what their JSON sources render to, and no
# measured figure is hand-copied into prose.
add_test(NAME readme_generated_blocks
         COMMAND /usr/bin/python3 "${CMAKE_CURRENT_SOURCE_DIR}/readme_blocks.py" check
                 --build-dir "${CMAKE_BINARY_DIR}")
set_tests_properties(readme_generated_blocks PROPERTIES LABELS docs TIMEOUT 60)
# The README check itself fails on a stale block, a hand-edited table, a missing result key, a
# broken link and a measured figure in prose, and passes otherwise (a throwaway tree).
add_test(NAME readme_generated_blocks_selftest
         COMMAND /usr/bin/python3 "${CMAKE_CURRENT_SOURCE_DIR}/readme_blocks_test.py")
set_tests_properties(readme_generated_blocks_selftest PROPERTIES LABELS docs TIMEOUT 120)
