find_package(GTest REQUIRED)
include(GoogleTest)

# hhadp_test(NAME <binary> LABEL <unit|integration|distributed> SOURCES ... LIBS ...)
# One test binary per library; each GoogleTest case becomes one CTest test.
function(hhadp_test)
  cmake_parse_arguments(T "" "NAME;LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} hhadp_flags GTest::gtest_main GTest::gmock)
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  # HHADP_TEST_TIMEOUT_S: the CTest timeout, which every wait of a test stays below.
  target_compile_definitions(${T_NAME} PRIVATE HHADP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                               HHADP_BINARY_DIR="${PROJECT_BINARY_DIR}"
                                               HHADP_TEST_TIMEOUT_S=${T_TIMEOUT})
  gtest_discover_tests(${T_NAME} PROPERTIES LABELS ${T_LABEL} TIMEOUT ${T_TIMEOUT}
                       DISCOVERY_TIMEOUT 60)
endfunction()

file(GLOB _test_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(_dir ${_test_dirs})
  get_filename_component(_name ${_dir} NAME)
  if(IS_DIRECTORY ${_dir} AND EXISTS ${_dir}/CMakeLists.txt AND NOT _name STREQUAL "support")
    add_subdirectory(${_dir})
  endif()
endforeach()
