# SPDX-License-Identifier: MIT
# alloc: fixed-memory primitives and the error vocabulary every library uses.
add_library(glossy_alloc STATIC
  src/allocation_counter.cpp
  src/arena.cpp
  src/crc32.cpp
  src/memory_plan.cpp
  src/status.cpp)
target_include_directories(glossy_alloc PUBLIC include)
target_link_libraries(glossy_alloc PUBLIC Threads::Threads)
glossy_target_warnings(glossy_alloc)
add_library(glossy::alloc ALIAS glossy_alloc)

# The allocation-counting hook (malloc, its relatives and operator new; src/allocation_hook.cpp);
# an object library so that linking it always takes effect.
add_library(glossy_alloc_hook OBJECT src/allocation_hook.cpp)
target_link_libraries(glossy_alloc_hook PUBLIC glossy_alloc)
glossy_target_warnings(glossy_alloc_hook)
