# test_*.cpp: fast unit tests (also run under ASan/UBSan).
# slow_*.cpp: long checks (100-seed rule safety, stochastic ADP vs exact DP).
file(GLOB TRAINER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
hhadp_test(NAME trainer_tests LABEL unit SOURCES ${TRAINER_TEST_SOURCES} LIBS hhadp::trainer)
file(GLOB TRAINER_SLOW_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/slow_*.cpp)
if(TRAINER_SLOW_SOURCES)
  hhadp_test(NAME trainer_slow_tests LABEL integration SOURCES ${TRAINER_SLOW_SOURCES}
             LIBS hhadp::trainer TIMEOUT 1800)
endif()
