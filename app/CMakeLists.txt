add_executable(hhadp main.cpp cmd_simulate.cpp cmd_steep.cpp)
target_link_libraries(hhadp PRIVATE hhadp::trainer hhadp::common CLI11::CLI11 hhadp_flags)
set_target_properties(hhadp PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
