# SPDX-License-Identifier: MIT
# mission: the pipeline of Fig. 1 as one deterministic object (front end per sample, back end
# per closed submap), and the loop closures it validates.
add_library(glossy_mission STATIC src/pipeline.cpp src/loop_closure.cpp src/from_config.cpp)
target_include_directories(glossy_mission PUBLIC include)
target_link_libraries(glossy_mission PUBLIC glossy_policy glossy_planning glossy_mapping
                      glossy_registration glossy_saliency glossy_features glossy_slam glossy_nav
                      glossy_submap glossy_status glossy_config glossy_hal)
glossy_target_warnings(glossy_mission)
