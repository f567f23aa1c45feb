cmake_minimum_required(VERSION 3.25)
project(hhadp VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HHADP_WERROR "Treat warnings as errors" OFF)
option(HHADP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HHADP_WITH_DDS "Build the Fast DDS and Cyclone DDS transports" ON)
option(HHADP_BUILD_TESTS "Build the tests" ON)
option(HHADP_BUILD_BENCH "Build the benchmarks" ON)

# Project-wide warning and sanitizer flags live on an interface target so that
# generated vendor code (idl/) is not held to them.
add_library(hhadp_flags INTERFACE)
target_compile_options(hhadp_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                             -Wno-sign-conversion)
if(HHADP_WERROR)
  target_compile_options(hhadp_flags INTERFACE -Werror)
endif()
target_include_directories(hhadp_flags INTERFACE ${PROJECT_SOURCE_DIR})
if(HHADP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
# toml++ header-only, with <charconv> float output: numbers are written in their
# shortest form that reads back exactly (0.28, not 0.28000000000000003). Every file
# that includes toml++ links this target, so all of them agree on the settings.
add_library(hhadp_toml INTERFACE)
target_include_directories(hhadp_toml SYSTEM INTERFACE
  $<TARGET_PROPERTY:tomlplusplus::tomlplusplus,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(hhadp_toml INTERFACE TOML_HEADER_ONLY=1 TOML_FLOAT_CHARCONV=1)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenSSL REQUIRED)
include(cmake/SuiteSparse.cmake)

configure_file(cmake/version.h.in ${PROJECT_BINARY_DIR}/generated/common/version.h @ONLY)

add_subdirectory(common)
if(HHADP_WITH_DDS)
  add_subdirectory(idl)
endif()
add_subdirectory(transport)
add_subdirectory(trainer)
add_subdirectory(worker)
add_subdirectory(report)
add_subdirectory(app)

if(HHADP_BUILD_TESTS OR HHADP_BUILD_BENCH)
  add_subdirectory(tests/support)
endif()
if(HHADP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HHADP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
