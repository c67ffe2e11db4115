# SPDX-License-Identifier: MIT
# status: what the operator sees, as plain fixed-size snapshot structs, and a publisher that a
# writer never blocks on and a reader never sees torn. A leaf: it knows neither the algorithms
# that fill it (algorithms/mission) nor the server that reads it (web/).
add_library(glossy_status STATIC src/snapshot.cpp)
target_include_directories(glossy_status PUBLIC include)
target_link_libraries(glossy_status PUBLIC glossy_alloc)
glossy_target_warnings(glossy_status)
add_library(glossy::status ALIAS glossy_status)
