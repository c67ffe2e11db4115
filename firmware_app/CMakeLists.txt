# SPDX-License-Identifier: MIT
# firmware_app: start-up shared by glossyd and the tools (config arguments, memory plan), and
# the glossyd executable.
# The HAL thread and its queues (small on purpose: its tests also build under ThreadSanitizer).
add_library(glossy_runtime STATIC src/hal_thread.cpp src/back_end_thread.cpp src/checkpoint.cpp)
target_include_directories(glossy_runtime PUBLIC include)
target_link_libraries(glossy_runtime PUBLIC glossy_alloc glossy_config glossy_hal glossy_status glossy_io
                      PRIVATE glossy_hal_replay)
glossy_target_warnings(glossy_runtime)

add_library(glossy_firmware_app STATIC src/memory_layout.cpp src/startup.cpp src/evaluation.cpp
            src/mission_run.cpp src/status_board.cpp
            src/number_option.cpp src/append_format.cpp)
target_include_directories(glossy_firmware_app PUBLIC include)
target_link_libraries(glossy_firmware_app PUBLIC glossy_runtime glossy_alloc glossy_config glossy_slam glossy_hal glossy_submap glossy_mapping
                      glossy_features glossy_saliency
                      glossy_planning glossy_hal_sim glossy_hal_replay glossy_hal_dds glossy_mission glossy_web glossy_io)
glossy_target_warnings(glossy_firmware_app)

add_executable(glossyd src/glossyd_main.cpp)
target_link_libraries(glossyd PRIVATE glossy_firmware_app glossy_alloc_hook)
glossy_target_warnings(glossyd)
