# test_*.cpp: fast unit tests (no child processes; also run under ASan/UBSan in CI).
# integ_*.cpp: tests that spawn gnuplot, chromium or the hhadp binary.
file(GLOB REPORT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
hhadp_test(NAME report_tests LABEL unit SOURCES ${REPORT_TEST_SOURCES}
           LIBS hhadp::report hhadp::policies hhadp::common)
file(GLOB REPORT_INTEG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/integ_*.cpp)
hhadp_test(NAME report_integration_tests LABEL integration SOURCES ${REPORT_INTEG_SOURCES}
           LIBS hhadp::report hhadp::policies hhadp::common TIMEOUT 600)
add_dependencies(report_integration_tests hhadp)
