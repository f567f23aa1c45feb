# The command line's one training entry point (app/training.h): how flags, files and
# presets resolve into a request. No processes are started. And the docs: every
# repository path README.md and docs/*.md name exists (test_doc_paths.cpp).
file(GLOB APP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
hhadp_test(NAME app_tests LABEL unit SOURCES ${APP_TEST_SOURCES} LIBS hhadp::app)
