# SPDX-License-Identifier: MIT
# slam: factors, pose graph, block Cholesky, ordering, solver, marginals, virtual odometry.
add_library(glossy_slam STATIC
  src/block_cholesky.cpp
  src/chordal.cpp
  src/factors.cpp
  src/g2o_io.cpp
  src/ordering.cpp
  src/pose_graph.cpp
  src/solver.cpp
  src/uncertainty.cpp)
target_include_directories(glossy_slam PUBLIC include)
target_link_libraries(glossy_slam PUBLIC glossy_geometry glossy_alloc PRIVATE glossy_io)
glossy_target_warnings(glossy_slam)
