# SPDX-License-Identifier: MIT
# Tests mirror the source tree. Labels: unit (fast, isolated), functional (a program or several
# components), system (slow, end to end).
add_library(glossy_test_support INTERFACE)
target_include_directories(glossy_test_support INTERFACE support)
target_link_libraries(glossy_test_support INTERFACE GTest::gtest glossy_alloc)

glossy_add_gtest(NAME alloc_tests LABEL unit
  SOURCES alloc/arena_test.cpp alloc/pool_test.cpp alloc/fixed_vector_test.cpp
          alloc/status_test.cpp alloc/memory_plan_test.cpp alloc/allocation_counter_test.cpp
          support/gtest_main.cpp
  LIBS glossy_alloc)

glossy_add_gtest(NAME spsc_queue_tests LABEL unit TIMEOUT 300
  SOURCES alloc/spsc_queue_test.cpp support/gtest_main.cpp
  LIBS glossy_alloc)

glossy_add_gtest(NAME config_tests LABEL unit
  SOURCES config/config_test.cpp app/memory_layout_test.cpp support/gtest_main.cpp
  LIBS glossy_config glossy_app nlohmann_json::nlohmann_json)

# Programs as an operator runs them.
function(glossy_add_cli_test name label)
  cmake_parse_arguments(C "WILL_FAIL" "REGEX" "COMMAND" ${ARGN})
  add_test(NAME ${name} COMMAND ${C_COMMAND} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES LABELS ${label} TIMEOUT 60)
  if(C_REGEX)
    set_tests_properties(${name} PROPERTIES PASS_REGULAR_EXPRESSION "${C_REGEX}")
  endif()
  if(C_WILL_FAIL)
    set_tests_properties(${name} PROPERTIES WILL_FAIL TRUE)
  endif()
endfunction()

glossy_add_cli_test(glossyd.default_plan functional
  COMMAND $<TARGET_FILE:glossyd> REGEX "memory plan .*slam\\.graph.*total")
glossy_add_cli_test(glossyd.default_exits_zero functional COMMAND $<TARGET_FILE:glossyd>)
glossy_add_cli_test(glossyd.over_budget_message functional
  COMMAND $<TARGET_FILE:glossyd> --set memory.budget_bytes=1000
  REGEX "refusing to start: memory plan needs [0-9]+ bytes .* but memory.budget_bytes is 1000; largest: submap.points")
glossy_add_cli_test(glossyd.over_budget_fails functional WILL_FAIL
  COMMAND $<TARGET_FILE:glossyd> --set memory.budget_bytes=1000)
glossy_add_cli_test(glossyd.bad_set_fails functional WILL_FAIL
  COMMAND $<TARGET_FILE:glossyd> --set map.voxel_resolution_m=-1)
glossy_add_cli_test(glossyd.bad_set_message functional
  COMMAND $<TARGET_FILE:glossyd> --set map.voxel_resolution_m=-1 --set nope.key=3
  REGEX "nope.key: unknown key.*map.voxel_resolution_m: out of range")
glossy_add_cli_test(glossyd.bad_argument_fails functional WILL_FAIL
  COMMAND $<TARGET_FILE:glossyd> --bogus)
glossy_add_cli_test(glossyd.help functional COMMAND $<TARGET_FILE:glossyd> --help REGEX "usage: glossyd")
glossy_add_cli_test(glossy.config_check functional
  COMMAND $<TARGET_FILE:glossy> config check REGEX "\\{\"ok\":true,\"hash\":\"[0-9a-f]+\"\\}")
glossy_add_cli_test(glossy.bench_alloc_runs functional
  COMMAND $<TARGET_FILE:glossy> bench alloc --benchmark_filter=alloc/arena_allocate
          --benchmark_min_time=0.01
  REGEX "alloc/arena_allocate/16")
glossy_add_cli_test(glossyd.no_heap_after_seal functional
  COMMAND $<TARGET_FILE:glossyd> REGEX "heap allocations after seal: 0\\)")
