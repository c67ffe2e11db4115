# SPDX-License-Identifier: MIT
# mapping: submap OctoMaps and the global virtual occupancy grid map.
add_library(glossy_mapping STATIC src/submap_map.cpp src/global_map.cpp src/octomap_mirror.cpp
            src/from_config.cpp)
target_include_directories(glossy_mapping PUBLIC include)
target_include_directories(glossy_mapping SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(glossy_mapping PUBLIC glossy_alloc glossy_geometry glossy_hal glossy_config
                      ${OCTOMAP_LIBRARIES})
glossy_target_warnings(glossy_mapping)
