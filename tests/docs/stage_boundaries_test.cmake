# Proves that cmake/VsdsStageBoundaries.cmake rejects an include that crosses the stage rules and
# accepts one that does not, on a copy of tests/docs/stage_fixture (stages low <- mid <- top, and
# other, which links low privately). Run by CTest as
#   cmake -DMODULE=<cmake/VsdsStageBoundaries.cmake> -DFIXTURE=<stage_fixture> -DWORK=<tmp> -P this
# Each case edits one file of the copy, configures (the compiler checks run once: the build
# directory is reused) and expects success or a failure naming file:line and the rule.

cmake_minimum_required(VERSION 3.18)
foreach(v MODULE FIXTURE WORK)
  if(NOT ${v})
    message(FATAL_ERROR "stage_boundaries_test: -D${v}=... expected")
  endif()
endforeach()
set(src "${WORK}/src")
set(bin "${WORK}/build")
file(REMOVE_RECURSE "${WORK}")
file(COPY "${FIXTURE}/" DESTINATION "${src}")

set(failures "")
set(never_link "")  # the fixture's NEVER_LINK rules (a cache variable of the fixture project)
function(configure_fixture result_var output_var)
  execute_process(COMMAND "${CMAKE_COMMAND}" -S "${src}" -B "${bin}" "-DVSDS_MODULE=${MODULE}"
                          "-DFIXTURE_NEVER_LINK=${never_link}"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  set(${result_var} ${rc} PARENT_SCOPE)
  set(${output_var} "${out}${err}" PARENT_SCOPE)
endfunction()

# expect_case(NAME FILE LINE EXPECT pass|fail [MATCH regex...])
# Appends LINE to FILE of the copy (none when FILE is "-"), configures, checks, restores FILE.
function(expect_case name file line expect)
  set(patterns ${ARGN})
  if(NOT file STREQUAL "-")
    file(READ "${src}/${file}" saved)
    file(APPEND "${src}/${file}" "${line}\n")
  endif()
  configure_fixture(rc out)
  if(NOT file STREQUAL "-")
    file(WRITE "${src}/${file}" "${saved}")
  endif()
  set(ok TRUE)
  if(expect STREQUAL "pass" AND NOT rc EQUAL 0)
    set(ok FALSE)
  elseif(expect STREQUAL "fail" AND rc EQUAL 0)
    set(ok FALSE)
  endif()
  foreach(p IN LISTS patterns)
    if(NOT out MATCHES "${p}")
      set(ok FALSE)
      set(out "${out}\n(missing: ${p})")
    endif()
  endforeach()
  if(ok)
    message(STATUS "case '${name}': ${expect}ed as expected")
  else()
    message(STATUS "case '${name}': expected ${expect}, configure returned ${rc}:\n${out}")
    set(failures "${failures};${name}" PARENT_SCOPE)
  endif()
endfunction()

# The fixture as it is: transitive includes (top -> low through mid), a stage's own internal header,
# a test including its stage's internal header, the app including what it links.
expect_case(clean - "" pass "stage include rules hold \\(4 stages, 13 files")
file(READ "${bin}/stage_graph.md" graph)
# The picture keeps direct links and drops the redundant ones (top -> low is reached through mid).
foreach(p "top --> mid" "mid --> low" "other --> low" "\\| `top` \\| low, mid \\|")
  if(NOT graph MATCHES "${p}")
    list(APPEND failures "graph lacks '${p}'")
  endif()
endforeach()
if(graph MATCHES "top --> low")
  list(APPEND failures "graph keeps the redundant arrow top --> low")
endif()

# An upstream include: low links nothing.
expect_case(upstream src/low/low.cc "#include \"mid/mid.h\"" fail
  "src/low/low.cc:4: #include \"mid/mid.h\": stage 'low' does not link stage 'mid'")
# A sibling include: other does not link top.
expect_case(sibling src/other/other.h "#include \"top/top.h\"" fail
  "src/other/other.h:3: #include \"top/top.h\": stage 'other' does not link stage 'top'")
# Another stage's internal header, although that stage is linked.
expect_case(internal src/top/top.cc "#include \"mid/internal/detail.h\"" fail
  "src/top/top.cc:8: #include \"mid/internal/detail.h\": 'mid/.../internal/' headers are internal")
# The app may include the public headers of what it links, never an internal one.
expect_case(app_internal apps/tool/main.cc "#include \"mid/internal/detail.h\"" fail
  "apps/tool/main.cc:7: #include \"mid/internal/detail.h\"")
# A stage linked only privately by what a target links is not that target's to include.
expect_case(private_link tests/other/other_test.cc "#include \"low/low.h\"" fail
  "tests/other/other_test.cc:4: #include \"low/low.h\": 'tests/other/' \\(links other_test\\) does not link stage 'low' \\(it may include other\\)")
# A test may include only what its target links.
expect_case(test_unlinked tests/low/low_test.cc "#include \"top/top.h\"" fail
  "tests/low/low_test.cc:4: #include \"top/top.h\": 'tests/low/' \\(links low_test\\)")
# A test of another stage may not include mid's internals.
expect_case(test_internal tests/low/low_test.cc "#include \"mid/internal/detail.h\"" fail
  "tests/low/low_test.cc:4: #include \"mid/internal/detail.h\"")
# Several violations are all reported.
expect_case(two src/low/low.h "#include \"mid/mid.h\"\n#include \"top/top.h\"" fail
  "2 include\\(s\\) cross" "src/low/low.h:3:" "src/low/low.h:4:")

# NEVER_LINK: top reaches low through mid's public link, and other links low privately: both are on
# their link lines; mid is on neither other's nor low's.
set(never_link "top=fx::low;other=fx::low")
expect_case(never_link_reached - "" fail
  "stage 'top' must never link fx::low, and links it: fx_top -> fx_mid -> fx_low"
  "stage 'other' must never link fx::low, and links it: fx_other -> fx_low")
set(never_link "other=fx::mid;low=fx::top")
expect_case(never_link_not_reached - "" pass)
set(never_link "nostage=fx::low")
expect_case(never_link_bad_rule - "" fail "NEVER_LINK 'nostage=fx::low': expected")
set(never_link "")

# Script mode (the CTest re-scan): an include added after the last configure is caught.
configure_fixture(rc out)
file(APPEND "${src}/src/mid/mid.h" "#include \"top/top.h\"\n")
execute_process(COMMAND "${CMAKE_COMMAND}" "-DVSDS_STAGE_RULES=${bin}/stage_rules.cmake" -P "${MODULE}"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT "${out}${err}" MATCHES "src/mid/mid.h:3: #include \"top/top.h\"")
  list(APPEND failures "script mode did not reject src/mid/mid.h:3 (rc ${rc}): ${out}${err}")
endif()

if(failures)
  message(FATAL_ERROR "stage boundary check misbehaves: ${failures}")
endif()
message(STATUS "stage boundary check: every case behaves")
