# The monitor over loopback with real sockets (cpp-httplib's client), and the end-to-end test with
# headless chromium against `vsds run --monitor` (skips when chromium or selenium is absent).
vsds_add_test(monitor_test SOURCES monitor_test.cc DEPS vsds::monitor TIMEOUT 120)
target_compile_definitions(monitor_test PRIVATE VSDS_BINARY="$<TARGET_FILE:vsds>")
add_dependencies(monitor_test vsds)
# Debian's python3 (python3-selenium is a Debian package), as the docs checks use.
if(EXISTS /usr/bin/python3)
  add_test(NAME monitor_browser_e2e
           COMMAND /usr/bin/python3 "${CMAKE_CURRENT_SOURCE_DIR}/browser_e2e.py"
                   --vsds "$<TARGET_FILE:vsds>" --source "${PROJECT_SOURCE_DIR}"
                   --work "${CMAKE_BINARY_DIR}/tmp/monitor_e2e")
  vsds_test_timeout(e2e_timeout 300)
  set_tests_properties(monitor_browser_e2e PROPERTIES TIMEOUT ${e2e_timeout} SKIP_RETURN_CODE 77)
endif()
