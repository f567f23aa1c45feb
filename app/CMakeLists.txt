# hhadp::app: the subcommands of the `hhadp` CLI and the one training entry point
# (training.h); the executable is main.cpp over it.
file(READ ${PROJECT_SOURCE_DIR}/deploy/dds/cyclone-loopback.xml HHADP_CYCLONE_LOOPBACK_XML)
# Without the XML declaration and the comment: what Cyclone reads inline.
string(REGEX REPLACE "<\\?xml[^>]*\\?>" "" HHADP_CYCLONE_LOOPBACK_XML "${HHADP_CYCLONE_LOOPBACK_XML}")
string(REGEX REPLACE "<!--([^-]|-[^-])*-->" "" HHADP_CYCLONE_LOOPBACK_XML "${HHADP_CYCLONE_LOOPBACK_XML}")
string(STRIP "${HHADP_CYCLONE_LOOPBACK_XML}" HHADP_CYCLONE_LOOPBACK_XML)
configure_file(cyclone_loopback.h.in ${PROJECT_BINARY_DIR}/generated/app/cyclone_loopback.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
                                       ${PROJECT_SOURCE_DIR}/deploy/dds/cyclone-loopback.xml)

add_library(hhadp_app STATIC
  cmd_simulate.cpp cmd_steep.cpp cmd_plot.cpp cmd_report.cpp cmd_evaluate.cpp cmd_tune.cpp cmd_train.cpp
  cmd_export.cpp cmd_drive.cpp cmd_dp.cpp cmd_distributed.cpp training.cpp training_request.cpp
  dds_args.cpp local_workers.cpp stop_signals.cpp)
add_library(hhadp::app ALIAS hhadp_app)
target_include_directories(hhadp_app PUBLIC ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(hhadp_app
  PUBLIC hhadp::report hhadp::worker hhadp::distributed hhadp::policies hhadp::learning hhadp::common CLI11::CLI11
         nlohmann_json::nlohmann_json
  PRIVATE hhadp_flags)
target_compile_definitions(hhadp_app PRIVATE HHADP_SOURCE_DIR_STR="${PROJECT_SOURCE_DIR}")

add_executable(hhadp main.cpp)
target_link_libraries(hhadp PRIVATE hhadp::app hhadp_flags)
set_target_properties(hhadp PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
