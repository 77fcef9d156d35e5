cmake_minimum_required(VERSION 3.25)

# Default to an optimized build before project() so single-config generators pick it up.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

project(qsfv VERSION 0.1.0 LANGUAGES C CXX)

option(QSFV_BUILD_TESTS "Build the GoogleTest suites" ON)
option(QSFV_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(QSFV_WERROR "Treat warnings in qsfv code as errors" ON)
option(QSFV_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(QsfvDependencies)

# ---------------------------------------------------------------------------
# Warnings and sanitizers for our own targets only.
add_library(qsfv_warnings INTERFACE)
target_compile_options(qsfv_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic $<$<BOOL:${QSFV_WERROR}>:-Werror>>)
if(QSFV_SANITIZE)
  target_compile_options(qsfv_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(qsfv_warnings INTERFACE -fsanitize=address,undefined)
endif()

# ---------------------------------------------------------------------------
# The library: models <- qsf <- verify <- {domain, gain_opt}; reports reads files only.
file(GLOB QSFV_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/models/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/qsf/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/verify/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/domain/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/gain_opt/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/reports/*.cpp)
list(FILTER QSFV_SOURCES EXCLUDE REGEX ".*_main\\.cpp$")

add_library(qsfv STATIC ${QSFV_SOURCES})
target_compile_features(qsfv PUBLIC cxx_std_20)
target_include_directories(qsfv PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(qsfv PUBLIC QSFV_VERSION="${PROJECT_VERSION}"
  QSFV_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(qsfv
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
         SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense
         NLopt::nlopt_cxx hdf5::hdf5_cpp hdf5::hdf5
  PRIVATE qsfv_warnings)
if(OpenMP_CXX_FOUND)
  target_link_libraries(qsfv PUBLIC OpenMP::OpenMP_CXX)
endif()

# One executable per job.
foreach(job verify domain gain_opt report)
  if(job STREQUAL "report")
    set(dir reports)
  else()
    set(dir ${job})
  endif()
  add_executable(${job} ${dir}/${job}_main.cpp)
  target_link_libraries(${job} PRIVATE qsfv CLI11::CLI11 qsfv_warnings)
endforeach()

if(QSFV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(QSFV_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
