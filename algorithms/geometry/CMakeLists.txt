# SPDX-License-Identifier: MIT
# geometry: SO(3)/SE(3), Euler ZYX, the XYH and ZPR projections, and their Jacobians.
add_library(glossy_geometry STATIC src/se3.cpp src/projections.cpp)
target_include_directories(glossy_geometry PUBLIC include)
target_link_libraries(glossy_geometry PUBLIC Eigen3::Eigen)
glossy_target_warnings(glossy_geometry)
