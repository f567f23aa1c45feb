# Generates the DDS type support for both vendors from idl/hhadp.idl at build
# time (generated code is never checked in). Generated code is compiled without
# hhadp_flags, i.e. without our warnings/-Werror.
#   hhadp_idl_fastdds : fastddsgen 2.3 output  (include "fastdds_gen/hhadpPubSubTypes.h")
#   hhadp_idl_cyclone : idlc 0.10 output       (include "cyclone_gen/hhadp.h")
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(CycloneDDS REQUIRED)
find_program(HHADP_FASTDDSGEN fastddsgen REQUIRED)

set(HHADP_IDL_FILE ${CMAKE_CURRENT_SOURCE_DIR}/hhadp.idl)
set(_fast_dir ${CMAKE_CURRENT_BINARY_DIR}/fastdds_gen)
set(_fast_outputs ${_fast_dir}/hhadp.cxx ${_fast_dir}/hhadp.h ${_fast_dir}/hhadpPubSubTypes.cxx
                  ${_fast_dir}/hhadpPubSubTypes.h)
add_custom_command(
  OUTPUT ${_fast_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_fast_dir}
  COMMAND ${HHADP_FASTDDSGEN} -replace -d ${_fast_dir} ${HHADP_IDL_FILE}
  DEPENDS ${HHADP_IDL_FILE}
  COMMENT "fastddsgen hhadp.idl"
  VERBATIM)
add_library(hhadp_idl_fastdds STATIC ${_fast_dir}/hhadp.cxx ${_fast_dir}/hhadpPubSubTypes.cxx)
target_include_directories(hhadp_idl_fastdds SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(hhadp_idl_fastdds PUBLIC fastrtps fastcdr)
set_target_properties(hhadp_idl_fastdds PROPERTIES POSITION_INDEPENDENT_CODE ON)

# idlc_generate() writes into the current binary dir, so it runs in a
# subdirectory whose binary dir is .../idl/cyclone_gen (keeps the two hhadp.h apart).
add_subdirectory(cyclone ${CMAKE_CURRENT_BINARY_DIR}/cyclone_gen)
