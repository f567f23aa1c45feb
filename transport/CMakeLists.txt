# hhadp::transport: the in-process transport always; Fast DDS and Cyclone DDS
# when HHADP_WITH_DDS. Vendor headers stay inside this folder's .cpp files.
find_package(tinyxml2 REQUIRED)

add_library(hhadp_transport STATIC transport.cpp inproc_transport.cpp qos_profile.cpp)
add_library(hhadp::transport ALIAS hhadp_transport)
target_include_directories(hhadp_transport PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hhadp_transport PRIVATE hhadp_flags tinyxml2::tinyxml2)
target_compile_definitions(
  hhadp_transport PRIVATE HHADP_DEFAULT_QOS_FILE="${PROJECT_SOURCE_DIR}/deploy/dds/qos.xml")

if(HHADP_WITH_DDS)
  find_package(CycloneDDS REQUIRED)  # imported targets are directory-scoped
  target_sources(hhadp_transport PRIVATE fastdds_transport.cpp cyclone_transport.cpp)
  target_link_libraries(hhadp_transport PRIVATE hhadp_idl_fastdds hhadp_idl_cyclone)
  target_compile_definitions(
    hhadp_transport
    PUBLIC HHADP_WITH_DDS
    PRIVATE HHADP_CYCLONE_SECURITY_DIR="$<TARGET_FILE_DIR:CycloneDDS::dds_security_auth>")
endif()

# transport_probe: a separate process for the mixed-vendor and security tests.
add_executable(transport_probe probe_main.cpp)
target_link_libraries(transport_probe PRIVATE hhadp_transport hhadp_flags)

# transport_bench: observation ingest throughput, worker process -> coordinator.
add_executable(transport_bench bench_main.cpp)
target_link_libraries(transport_bench PRIVATE hhadp_transport hhadp_flags)
