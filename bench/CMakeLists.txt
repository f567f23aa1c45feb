# Benchmarks of the train models (docs/PERFORMANCE.md, "Train models").
find_package(benchmark REQUIRED)
add_executable(hhadp_bench_models bench_models.cpp)
target_link_libraries(hhadp_bench_models PRIVATE hhadp::common hhadp_flags benchmark::benchmark)
target_compile_definitions(hhadp_bench_models PRIVATE HHADP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
