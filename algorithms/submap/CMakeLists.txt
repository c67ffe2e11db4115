# SPDX-License-Identifier: MIT
# submap: sonar scans into submaps in their base frame.
add_library(glossy_submap STATIC src/submap_builder.cpp)
target_include_directories(glossy_submap PUBLIC include)
target_link_libraries(glossy_submap PUBLIC glossy_alloc glossy_geometry glossy_hal)
glossy_target_warnings(glossy_submap)
