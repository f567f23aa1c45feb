# test_*.cpp: fast unit tests (also run under ASan/UBSan).
# slow_*.cpp: long checks (100-seed rule safety, stochastic ADP vs exact DP).
file(GLOB TRAINER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
hhadp_test(NAME trainer_tests LABEL unit SOURCES ${TRAINER_TEST_SOURCES}
           LIBS hhadp::policies hhadp::distributed)
file(GLOB TRAINER_SLOW_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/slow_*.cpp)
if(TRAINER_SLOW_SOURCES)
  hhadp_test(NAME trainer_slow_tests LABEL integration SOURCES ${TRAINER_SLOW_SOURCES}
             LIBS hhadp::policies TIMEOUT 1800)
endif()
# examples/read_table.py on a freshly trained table, drive and evaluate adp:DIR.
add_test(NAME cli_table_example
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli_table_example.sh $<TARGET_FILE:hhadp>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_table_example)
set_tests_properties(cli_table_example PROPERTIES LABELS integration TIMEOUT 600)
