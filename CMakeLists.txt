# SPDX-License-Identifier: MIT
cmake_minimum_required(VERSION 3.25)
project(glossy VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(GLOSSY_SANITIZE OFF CACHE STRING "OFF, ON (ASan + UBSan) or thread (TSan)")
option(GLOSSY_WERROR "Treat compiler warnings as errors" OFF)
option(GLOSSY_BENCH "Build the Google Benchmark suites into `glossy bench`" ON)
option(GLOSSY_BENCH_CERES "Also benchmark Ceres on the same pose graphs (needs libceres-dev)" OFF)
option(GLOSSY_FUZZ "Build the libFuzzer targets (needs clang; use with GLOSSY_SANITIZE=ON)" OFF)
option(GLOSSY_BENCH_PCL "Also benchmark PCL on the same point clouds (needs libpcl-dev)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GlossyWarnings)
include(GlossySanitizers)
include(GlossyDependencies)
include(GlossyEmbed)
include(GlossyTesting)

# Where tests find ../shared/data (absent is fine: those tests skip with a message).
set(GLOSSY_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Public reference data used by external checks")

enable_testing()

add_subdirectory(alloc)
add_subdirectory(io)
add_subdirectory(status)
add_subdirectory(config)
add_subdirectory(hal)
add_subdirectory(algorithms)
add_subdirectory(web)
add_subdirectory(firmware_app)
add_subdirectory(tools)
add_subdirectory(tests)
