# SPDX-License-Identifier: MIT
# planning: FCL collision checks, next-best-view RRT, sensor information gain, revisit paths.
add_library(glossy_planning STATIC src/collision.cpp src/nbv.cpp src/from_config.cpp)
target_include_directories(glossy_planning PUBLIC include)
target_link_libraries(glossy_planning PUBLIC glossy_mapping glossy_config PRIVATE fcl)
glossy_target_warnings(glossy_planning)
