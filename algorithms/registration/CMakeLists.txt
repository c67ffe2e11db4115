# SPDX-License-Identifier: MIT
# registration: ICP (point-to-point, point-to-plane); loop-closure validation to come (issue 5).
add_library(glossy_registration STATIC src/icp.cpp)
target_include_directories(glossy_registration PUBLIC include)
target_link_libraries(glossy_registration PUBLIC glossy_features)
glossy_target_warnings(glossy_registration)
