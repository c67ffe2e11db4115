# SPDX-License-Identifier: MIT
# policy: Algorithm 1 (revisit or explore) and the paper's baselines.
add_library(glossy_policy STATIC src/policy.cpp)
target_include_directories(glossy_policy PUBLIC include)
target_link_libraries(glossy_policy PUBLIC glossy_planning glossy_saliency glossy_slam glossy_config)
glossy_target_warnings(glossy_policy)
