# SPDX-License-Identifier: MIT
# config: the configuration schema, its loader, and the embedded default (default.json).
add_library(glossy_config STATIC src/config.cpp)
target_include_directories(glossy_config PUBLIC include)
target_link_libraries(glossy_config PRIVATE glossy_io nlohmann_json::nlohmann_json)
glossy_embed_file(glossy_config glossy_default_config_json default.json)
glossy_target_warnings(glossy_config)
add_library(glossy::config ALIAS glossy_config)
