hhadp_test(NAME distributed_tests LABEL unit SOURCES test_lease_book.cpp test_paced_snapshot.cpp
           test_announcement.cpp test_chunk_assembler.cpp test_fuzz_announcement.cpp
           test_refusals.cpp
           LIBS hhadp::worker hhadp::distributed hhadp::policies hhadp_toml)
hhadp_test(NAME distributed_inproc_tests LABEL integration SOURCES test_inproc_training.cpp
           LIBS hhadp::worker hhadp::distributed hhadp::policies TIMEOUT 600)

# Real `hhadp coordinator` / `hhadp worker` processes over DDS: faults (SIGKILL, test
# hooks: late results, a hung worker; coordinator kill + --resume), bad input from
# hhadp_inject, async convergence against serial training. Each test uses its own run
# id and DDS domain, so ctest -j2 can run them side by side.
if(HHADP_WITH_DDS)
  add_executable(hhadp_inject inject_main.cpp)
  target_link_libraries(hhadp_inject PRIVATE hhadp::transport nlohmann_json::nlohmann_json
                                             hhadp_flags)
  target_compile_definitions(hhadp_inject PRIVATE HHADP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  hhadp_test(NAME distributed_process_tests LABEL integration TIMEOUT 420
             SOURCES test_processes.cpp LIBS hhadp::worker hhadp::distributed hhadp::policies)
  target_compile_definitions(distributed_process_tests
                             PRIVATE HHADP_INJECT="$<TARGET_FILE:hhadp_inject>")
  add_dependencies(distributed_process_tests hhadp hhadp_inject)
  # The commands as a user runs them: JSON logs, `train --workers 2 --security-dir` with
  # hostile and unsecured transport_probe processes beside it.
  hhadp_test(NAME distributed_cli_tests LABEL integration TIMEOUT 300
             SOURCES test_cli.cpp LIBS hhadp::worker hhadp::distributed hhadp::policies)
  target_compile_definitions(distributed_cli_tests
                             PRIVATE HHADP_TRANSPORT_PROBE="$<TARGET_FILE:transport_probe>")
  add_dependencies(distributed_cli_tests hhadp transport_probe)
endif()
