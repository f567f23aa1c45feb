# Debian's SuiteSparse 5.x ships no CMake package config: find CHOLMOD and KLU by hand.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig REQUIRED)
add_library(hhadp_cholmod INTERFACE)
target_include_directories(hhadp_cholmod SYSTEM INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(hhadp_cholmod INTERFACE ${CHOLMOD_LIBRARY} ${SUITESPARSE_CONFIG_LIBRARY})

# KLU (sparse LU, complex interface klu_z_*) with the orderings it links against
# (AMD, COLAMD, BTF), listed explicitly so that static libraries link too.
find_path(KLU_INCLUDE_DIR klu.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(KLU_LIBRARY klu REQUIRED)
find_library(AMD_LIBRARY amd REQUIRED)
find_library(COLAMD_LIBRARY colamd REQUIRED)
find_library(BTF_LIBRARY btf REQUIRED)
add_library(hhadp_klu INTERFACE)
target_include_directories(hhadp_klu SYSTEM INTERFACE ${KLU_INCLUDE_DIR})
target_link_libraries(hhadp_klu INTERFACE ${KLU_LIBRARY} ${AMD_LIBRARY} ${COLAMD_LIBRARY}
                                          ${BTF_LIBRARY} ${SUITESPARSE_CONFIG_LIBRARY})
