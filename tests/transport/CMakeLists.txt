# transport_unit_tests (label unit, runs in the sanitizer CI): in-process
#   transport, option validation, QoS profile reader.
# transport_tests (label integration): Fast DDS / Cyclone DDS, in one process and
#   across real processes (transport_probe), and DDS-Security.
hhadp_test(NAME transport_unit_tests LABEL unit TIMEOUT 60
           SOURCES inproc_test.cpp options_test.cpp
           LIBS hhadp::transport)

if(HHADP_WITH_DDS)
  hhadp_test(NAME transport_tests LABEL integration TIMEOUT 90
             SOURCES dds_test.cpp security_test.cpp
             LIBS hhadp::transport hhadp::testing)
  target_compile_definitions(
    transport_tests PRIVATE HHADP_TRANSPORT_PROBE="$<TARGET_FILE:transport_probe>"
                            HHADP_MAKE_CERTS="${PROJECT_SOURCE_DIR}/deploy/security/make-certs.sh")
  add_dependencies(transport_tests transport_probe)
endif()
