# idlc (cyclonedds-tools) -> hhadp.c / hhadp.h in this binary dir (.../idl/cyclone_gen).
# idlc_generate() makes an INTERFACE library carrying the generated .c; linking it
# PRIVATE into a static library compiles the .c exactly once, here, without our
# warning flags.
idlc_generate(TARGET hhadp_idl_cyclone_sources FILES ${HHADP_IDL_FILE})
add_library(hhadp_idl_cyclone STATIC)
target_link_libraries(hhadp_idl_cyclone PRIVATE hhadp_idl_cyclone_sources PUBLIC CycloneDDS::ddsc)
target_include_directories(hhadp_idl_cyclone SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/..)
set_target_properties(hhadp_idl_cyclone PROPERTIES POSITION_INDEPENDENT_CODE ON)
