# Benchmarks of the train models (docs/PERFORMANCE.md, "Train models").
find_package(benchmark REQUIRED)
add_executable(hhadp_bench_models bench_models.cpp)
target_link_libraries(hhadp_bench_models PRIVATE hhadp::testing hhadp::common hhadp_flags
                                                  benchmark::benchmark)
target_compile_definitions(hhadp_bench_models PRIVATE HHADP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Value-table footprint and speed (docs/PERFORMANCE.md, "Value tables").
add_executable(hhadp_bench_tables bench_tables.cpp)
target_link_libraries(hhadp_bench_tables PRIVATE hhadp::learning hhadp_flags benchmark::benchmark)
# Benchmarks of the distributed trainer (docs/PERFORMANCE.md, "Distributed trainer").
if(HHADP_WITH_DDS)
  add_executable(hhadp_bench_distributed bench_distributed.cpp)
  target_link_libraries(hhadp_bench_distributed PRIVATE hhadp::worker hhadp::distributed hhadp::policies hhadp::transport
                                                        nlohmann_json::nlohmann_json hhadp_flags)
  target_compile_definitions(hhadp_bench_distributed PRIVATE HHADP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                             HHADP_BINARY_DIR="${PROJECT_BINARY_DIR}")
endif()
