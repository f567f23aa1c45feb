add_library(hhadp_common STATIC
  track.cpp
  archive.cpp
  child_process.cpp
  scenario.cpp
  toml_reader.cpp
  group_model.cpp
  brake_rules.cpp
  policy.cpp
  simulator.cpp
  simulator_full.cpp
  steep.cpp
  progress.cpp
  chain_solver.cpp
  full_model.cpp
  rule_policies.cpp
  fault_injection.cpp
)
add_library(hhadp::common ALIAS hhadp_common)
target_include_directories(hhadp_common PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(hhadp_common
  PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE hhadp_flags hhadp_toml hhadp_cholmod hhadp_klu OpenSSL::Crypto spdlog::spdlog)
