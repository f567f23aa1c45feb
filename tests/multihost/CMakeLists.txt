# Multi-host test on one machine: coordinator and two workers in three network
# namespaces on a bridge, multicast off, unicast peers; the trained table must be
# bit-identical to a single-host (loopback) run. Needs root (ip netns); CTest
# reports SKIPPED (exit 77) where namespaces cannot be created. See
# netns_training.sh and docs/DEPLOY.md.
if(NOT HHADP_WITH_DDS)
  return()
endif()

set(_script ${CMAKE_CURRENT_SOURCE_DIR}/netns_training.sh)
# name | coordinator vendor | worker vendor | whose addresses the workers list
set(_cases "fastdds:fastdds:fastdds:all" "cyclone:cyclone:cyclone:all"
           "mixed:fastdds:cyclone:coordinator")
foreach(_case ${_cases})
  string(REPLACE ":" ";" _f ${_case})
  list(GET _f 0 _name)
  list(GET _f 1 _coord)
  list(GET _f 2 _workers)
  list(GET _f 3 _peers)
  add_test(NAME multihost.netns_sync_${_name}
           COMMAND bash ${_script} --hhadp $<TARGET_FILE:hhadp> --source ${PROJECT_SOURCE_DIR}
                   --coordinator-dds ${_coord} --worker-dds ${_workers} --worker-peers ${_peers})
  set_tests_properties(multihost.netns_sync_${_name} PROPERTIES LABELS integration TIMEOUT 180
                                                                 SKIP_RETURN_CODE 77)
endforeach()
