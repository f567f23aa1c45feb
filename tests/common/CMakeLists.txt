# test_*.cpp: fast unit tests (also run under ASan/UBSan in CI).
# slow_*.cpp: long physics checks (whole trips against the reference integrator).
file(GLOB COMMON_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
hhadp_test(NAME common_tests LABEL unit SOURCES ${COMMON_TEST_SOURCES} LIBS hhadp::common)
file(GLOB COMMON_SLOW_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/slow_*.cpp)
if(COMMON_SLOW_SOURCES)
  hhadp_test(NAME common_slow_tests LABEL integration SOURCES ${COMMON_SLOW_SOURCES}
             LIBS hhadp::testing hhadp::common TIMEOUT 900)
endif()
