# SPDX-License-Identifier: MIT
# features: point-cloud files, kd-tree, normals (Harris3D and SHOT to come, issue 5).
add_library(glossy_features STATIC src/cloud_bundle.cpp src/kdtree.cpp src/normals.cpp src/point_cloud_io.cpp
  src/shot.cpp src/harris.cpp src/describe.cpp)
target_include_directories(glossy_features PUBLIC include)
target_link_libraries(glossy_features PUBLIC glossy_alloc Eigen3::Eigen PRIVATE glossy_io)
glossy_target_warnings(glossy_features)
