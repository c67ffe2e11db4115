# SPDX-License-Identifier: MIT
# nav: dead reckoning from DVL + AHRS + depth.
add_library(glossy_nav STATIC src/dead_reckoning.cpp)
target_include_directories(glossy_nav PUBLIC include)
target_link_libraries(glossy_nav PUBLIC glossy_geometry glossy_hal)
glossy_target_warnings(glossy_nav)
