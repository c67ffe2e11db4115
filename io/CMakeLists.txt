# SPDX-License-Identifier: MIT
# io: reading input files as a hostile user may give them: regular files only, bounded in size,
# never blocking on a FIFO or device; JSON with bounded nesting, finite numbers and unique keys.
add_library(glossy_io STATIC src/file.cpp src/json.cpp src/ply.cpp)
target_include_directories(glossy_io PUBLIC include)
target_link_libraries(glossy_io PUBLIC glossy_alloc nlohmann_json::nlohmann_json)
glossy_target_warnings(glossy_io)
add_library(glossy::io ALIAS glossy_io)
