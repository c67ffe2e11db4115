# SPDX-License-Identifier: MIT
# tools: the `glossy` command-line program and its verbs; benchmark suites behind GLOSSY_BENCH.
add_executable(glossy src/glossy_main.cpp src/config_verb.cpp src/bench_verb.cpp
  src/posegraph_verb.cpp)
target_include_directories(glossy PRIVATE include)
target_link_libraries(glossy PRIVATE glossy_app glossy_slam benchmark::benchmark glossy_alloc_hook)
glossy_target_warnings(glossy)

if(GLOSSY_BENCH)
  # An object library, so that every benchmark's static registration is linked in.
  add_library(glossy_bench_suites OBJECT bench/alloc_bench.cpp)
  target_link_libraries(glossy_bench_suites PUBLIC glossy_alloc benchmark::benchmark)
  glossy_target_warnings(glossy_bench_suites)
  target_link_libraries(glossy PRIVATE glossy_bench_suites)
endif()
