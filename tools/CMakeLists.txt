# SPDX-License-Identifier: MIT
# tools: the `glossy` command-line program and its verbs; benchmark suites behind GLOSSY_BENCH.
# glossy eval's pure part (statistics, metrics, results.csv, tables): a library, unit-tested.
add_library(glossy_tools_eval STATIC src/eval.cpp)
target_include_directories(glossy_tools_eval PUBLIC include)
target_link_libraries(glossy_tools_eval PUBLIC glossy_alloc PRIVATE glossy_firmware_app glossy_io
                      nlohmann_json::nlohmann_json)
glossy_target_warnings(glossy_tools_eval)

add_executable(glossy src/glossy_main.cpp src/config_verb.cpp src/bench_verb.cpp
  src/posegraph_verb.cpp src/icp_verb.cpp src/features_verb.cpp
  src/vocab_verb.cpp src/cloud_features.cpp src/sim_verb.cpp src/sim_dds.cpp src/log_verb.cpp src/map_verb.cpp
  src/eval_verb.cpp
)
target_include_directories(glossy PRIVATE include)
target_link_libraries(glossy PRIVATE glossy_tools_eval glossy_firmware_app glossy_slam glossy_registration glossy_saliency
                      glossy_hal_sim glossy_hal_replay glossy_hal_dds glossy_nav glossy_submap glossy_mapping
                      glossy_io benchmark::benchmark
                      glossy_alloc_hook)
glossy_target_warnings(glossy)

if(GLOSSY_BENCH)
  # An object library, so that every benchmark's static registration is linked in.
  add_library(glossy_bench_suites OBJECT bench/alloc_bench.cpp bench/posegraph_bench.cpp
    bench/features_bench.cpp bench/hal_bench.cpp bench/maps_bench.cpp)
  target_link_libraries(glossy_bench_suites PUBLIC glossy_alloc glossy_slam glossy_registration
    glossy_saliency glossy_hal_sim glossy_hal_replay glossy_firmware_app benchmark::benchmark)
  target_compile_definitions(glossy_bench_suites PRIVATE
    GLOSSY_SHARED_DATA_DIR="${GLOSSY_SHARED_DATA_DIR}" GLOSSY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  glossy_target_warnings(glossy_bench_suites)
  target_link_libraries(glossy PRIVATE glossy_bench_suites)
  target_include_directories(glossy_bench_suites PRIVATE bench)
  if(GLOSSY_BENCH_PCL)
    # Peer comparison only: PCL is no dependency of Glossy (install libpcl-dev to use it).
    find_package(PCL 1.13 REQUIRED COMPONENTS common features keypoints registration search kdtree)
    add_library(glossy_bench_pcl OBJECT bench/pcl_peer_bench.cpp)
    target_include_directories(glossy_bench_pcl PRIVATE bench ${PCL_INCLUDE_DIRS})
    target_compile_definitions(glossy_bench_pcl PRIVATE ${PCL_DEFINITIONS})
    target_link_libraries(glossy_bench_pcl PUBLIC glossy_registration benchmark::benchmark ${PCL_LIBRARIES})
    target_link_libraries(glossy PRIVATE glossy_bench_pcl)
  endif()
  if(GLOSSY_BENCH_CERES)
    # Peer comparison only: Ceres is no dependency of Glossy (install libceres-dev to use it).
    find_package(Ceres REQUIRED)
    add_library(glossy_bench_ceres STATIC bench/ceres_pose_graph.cpp)
    target_link_libraries(glossy_bench_ceres PUBLIC glossy_slam Ceres::ceres)
    target_compile_definitions(glossy_bench_suites PRIVATE GLOSSY_BENCH_CERES)
    target_include_directories(glossy_bench_suites PRIVATE bench)
    target_link_libraries(glossy_bench_suites PUBLIC glossy_bench_ceres)
  endif()
endif()
