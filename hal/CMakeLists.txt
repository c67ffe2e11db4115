# SPDX-License-Identifier: MIT
# hal: messages and interfaces (glossy_hal), the simulator (glossy_sim), logs and replay
# (glossy_replay) and the vehicle link over Cyclone DDS (glossy_dds).
add_library(glossy_hal STATIC src/interfaces.cpp)
target_include_directories(glossy_hal PUBLIC include)
target_link_libraries(glossy_hal PUBLIC glossy_alloc)
glossy_target_warnings(glossy_hal)

add_library(glossy_sim STATIC sim/src/world.cpp sim/src/sim_hal.cpp sim/src/surveys.cpp)
target_include_directories(glossy_sim PUBLIC sim/include)
target_link_libraries(glossy_sim PUBLIC glossy_hal glossy_geometry glossy_config Eigen3::Eigen
                      PRIVATE nlohmann_json::nlohmann_json)
glossy_target_warnings(glossy_sim)

add_library(glossy_replay STATIC replay/src/log_format.cpp replay/src/recorder.cpp
            replay/src/replay_hal.cpp)
target_include_directories(glossy_replay PUBLIC replay/include)
target_link_libraries(glossy_replay PUBLIC glossy_hal)
glossy_target_warnings(glossy_replay)
