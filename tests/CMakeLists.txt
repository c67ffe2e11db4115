# SPDX-License-Identifier: MIT
# Tests mirror the source tree. Labels: unit (fast, isolated), functional (a program or several
# components), system (slow, end to end).
add_library(glossy_test_support INTERFACE)
target_include_directories(glossy_test_support INTERFACE support)
target_link_libraries(glossy_test_support INTERFACE GTest::gtest glossy_alloc Eigen3::Eigen)

glossy_add_gtest(NAME alloc_tests LABEL unit
  SOURCES alloc/arena_test.cpp alloc/pool_test.cpp alloc/fixed_vector_test.cpp
          alloc/status_test.cpp alloc/memory_plan_test.cpp alloc/allocation_counter_test.cpp
          alloc/ring_test.cpp
          support/gtest_main.cpp
  LIBS glossy_alloc Eigen3::Eigen)

glossy_add_gtest(NAME spsc_queue_tests LABEL unit TIMEOUT 300
  SOURCES alloc/spsc_queue_test.cpp support/gtest_main.cpp
  LIBS glossy_alloc)

glossy_add_gtest(NAME status_tests LABEL unit
  SOURCES status/publisher_test.cpp support/gtest_main.cpp
  LIBS glossy_status)

# The HAL thread (glossyd's runtime), against the simulator driven inline; also built under
# ThreadSanitizer by .ci/run.
glossy_add_gtest(NAME hal_thread_tests LABEL unit
  SOURCES firmware_app/hal_thread_test.cpp firmware_app/checkpoint_test.cpp
    firmware_app/back_end_thread_test.cpp support/gtest_main.cpp
  LIBS glossy_runtime glossy_mission glossy_hal_sim glossy_hal_replay glossy_config)

glossy_add_gtest(NAME web_render_tests LABEL unit
  SOURCES web/render_test.cpp support/gtest_main.cpp
  LIBS glossy_web nlohmann_json::nlohmann_json)

glossy_add_gtest(NAME config_tests LABEL unit
  SOURCES config/config_test.cpp firmware_app/memory_layout_test.cpp support/gtest_main.cpp
  LIBS glossy_config glossy_firmware_app nlohmann_json::nlohmann_json)

# Programs as an operator runs them: exact exit code (a crash fails) and an output pattern.
# REQUIRES lists files (the public reference data) without which the test reports SKIPPED
# with the reason instead of running; it stays registered either way.
function(glossy_add_cli_test name label)
  cmake_parse_arguments(C "" "EXIT;REGEX" "COMMAND;REQUIRES" ${ARGN})
  if(NOT DEFINED C_EXIT)
    set(C_EXIT 0)
  endif()
  string(REPLACE ";" "|" cmd "${C_COMMAND}")
  set(args -DCMD=${cmd} -DEXIT=${C_EXIT})
  if(DEFINED C_REQUIRES)
    string(REPLACE ";" "|" requires "${C_REQUIRES}")
    list(APPEND args "-DREQUIRES=${requires}")
  endif()
  # Last: a regex with an unbalanced '[' would swallow the list elements after it.
  if(DEFINED C_REGEX)
    list(APPEND args "-DREGEX=${C_REGEX}")
  endif()
  add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} ${args} -P ${CMAKE_CURRENT_SOURCE_DIR}/expect_run.cmake
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(${name} PROPERTIES LABELS ${label} TIMEOUT 60
                       SKIP_REGULAR_EXPRESSION "SKIPPED: reference data")
endfunction()

glossy_add_cli_test(glossyd.default_plan functional
  COMMAND $<TARGET_FILE:glossyd> REGEX "memory plan .*slam\\.graph.*total")
# The malloc-level counter sees every allocation after the plan is sealed (stdio's buffer was one).
glossy_add_cli_test(glossyd.no_heap_after_seal functional
  COMMAND $<TARGET_FILE:glossyd> REGEX "heap allocations after seal: 0\\)")
glossy_add_cli_test(glossyd.over_budget functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --set memory.budget_bytes=1000
  REGEX "refusing to start: memory plan needs [0-9]+ bytes .* but memory.budget_bytes is 1000; largest: submap.points")
glossy_add_cli_test(glossyd.bad_set functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --set map.voxel_resolution_m=-1 --set nope.key=3
  REGEX "nope.key: unknown key.*map.voxel_resolution_m: out of range")
glossy_add_cli_test(glossyd.bad_argument functional EXIT 2
  COMMAND $<TARGET_FILE:glossyd> --bogus REGEX "unknown argument '--bogus'")
glossy_add_cli_test(glossyd.missing_value functional EXIT 2
  COMMAND $<TARGET_FILE:glossyd> --config REGEX "--config needs a value")
glossy_add_cli_test(glossyd.missing_file functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --config /nonexistent.json REGEX "/nonexistent.json: cannot open")
glossy_add_cli_test(glossyd.help functional COMMAND $<TARGET_FILE:glossyd> --help REGEX "usage: glossyd")
glossy_add_cli_test(glossy.config_check functional
  COMMAND $<TARGET_FILE:glossy> config check REGEX "\\{\"ok\":true,\"hash\":\"[0-9a-f]+\"\\}")
glossy_add_cli_test(glossy.config_schema functional
  COMMAND $<TARGET_FILE:glossy> config schema REGEX "queues.sonar_depth +integer +\\[1, 65536\\]")
# glossy posegraph on the public benchmarks (SKIPPED, with the reason, without ../shared/data).
set(small_grid ${GLOSSY_SHARED_DATA_DIR}/posegraphs/smallGrid3D.g2o)
set(bunny ${GLOSSY_SHARED_DATA_DIR}/pointclouds/bun0.pcd ${GLOSSY_SHARED_DATA_DIR}/pointclouds/bun4.pcd)
glossy_add_cli_test(glossy.posegraph_optimize functional REQUIRES ${small_grid}
  COMMAND $<TARGET_FILE:glossy> posegraph optimize ${GLOSSY_SHARED_DATA_DIR}/posegraphs/smallGrid3D.g2o
          -o ${CMAKE_CURRENT_BINARY_DIR}/smallGrid3D.out.g2o --init chordal
  REGEX "\"final_chi2\":1025\\.[34][0-9]*,\"iterations\":[0-9]+,\"converged\":true")
glossy_add_cli_test(glossy.posegraph_marginals functional REQUIRES ${small_grid}
  COMMAND $<TARGET_FILE:glossy> posegraph marginals ${GLOSSY_SHARED_DATA_DIR}/posegraphs/smallGrid3D.g2o --pose 124
  REGEX "\"covariance\":\\[\\[0\\.16")
glossy_add_cli_test(glossy.posegraph_fixed_pose functional EXIT 1 REQUIRES ${small_grid}
  COMMAND $<TARGET_FILE:glossy> posegraph marginals ${GLOSSY_SHARED_DATA_DIR}/posegraphs/smallGrid3D.g2o --pose 0
  REGEX "vertex 0: solver: variable 0 is fixed")
glossy_add_cli_test(glossy.icp_bun0_bun4 functional REQUIRES ${bunny}
  COMMAND $<TARGET_FILE:glossy> icp ${GLOSSY_SHARED_DATA_DIR}/pointclouds/bun0.pcd
          ${GLOSSY_SHARED_DATA_DIR}/pointclouds/bun4.pcd --max-corr 0.05 --max-iter 50
  REGEX "\"transform\":\\[0\\.88[0-9]*,.*\"converged\":true")
glossy_add_cli_test(glossy.features_bun0 functional REQUIRES ${bunny}
  COMMAND $<TARGET_FILE:glossy> features ${GLOSSY_SHARED_DATA_DIR}/pointclouds/bun0.pcd
          --normal-radius 0.04 --shot-radius 0.04 --harris-radius 0.01 --harris-threshold 0
          --shot-at all -o ${CMAKE_CURRENT_BINARY_DIR}/bun0
  REGEX "\"points\":397,\"valid_normals\":397,.*\"shot_computed\":397,\"shot_valid\":397")
glossy_add_cli_test(glossy.vocab_build functional REQUIRES ${bunny}
  COMMAND $<TARGET_FILE:glossy> vocab build ${GLOSSY_SHARED_DATA_DIR}/pointclouds/bun0.pcd
          ${GLOSSY_SHARED_DATA_DIR}/pointclouds/bun4.pcd --words 5 --normal-radius 0.04
          --shot-radius 0.04 --harris-radius 0.01 --harris-threshold 0
          -o ${CMAKE_CURRENT_BINARY_DIR}/bunny.vocab
  REGEX "\"inputs\":2,\"submaps\":2,\"descriptors\":[1-9][0-9]*,\"words\":5")
glossy_add_cli_test(glossy.vocab_info functional REQUIRES ${bunny}
  COMMAND $<TARGET_FILE:glossy> vocab info ${CMAKE_CURRENT_BINARY_DIR}/bunny.vocab
  REGEX "\"ok\":true,\"words\":5,\"dimension\":352")
set_tests_properties(glossy.vocab_build PROPERTIES FIXTURES_SETUP cli_bunny_vocab)
set_tests_properties(glossy.vocab_info PROPERTIES FIXTURES_REQUIRED cli_bunny_vocab)
glossy_add_cli_test(glossy.vocab_info_missing functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> vocab info /nonexistent.vocab REGEX "cannot open")
glossy_add_cli_test(glossy.features_usage functional EXIT 2 COMMAND $<TARGET_FILE:glossy> features x.pcd
  REGEX "are required")
glossy_add_cli_test(glossy.icp_usage functional EXIT 2 COMMAND $<TARGET_FILE:glossy> icp a.pcd
  REGEX "expected SOURCE and TARGET")
glossy_add_cli_test(glossy.icp_missing_file functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> icp /nonexistent.pcd /nonexistent2.pcd REGEX "/nonexistent.pcd: cannot open")
glossy_add_cli_test(glossy.posegraph_missing_file functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> posegraph optimize /nonexistent.g2o REGEX "/nonexistent.g2o: cannot open")
glossy_add_cli_test(glossy.posegraph_usage functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> posegraph marginals x.g2o REGEX "marginals needs --pose ID")
# Hostile inputs of issue 17: memory over the budget, non-finite values, an unanchored vertex.
set(GLOSSY_SLAM_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/algorithms/slam/data)
glossy_add_cli_test(glossy.posegraph_over_budget functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> posegraph optimize ${GLOSSY_SLAM_TEST_DATA}/disconnected.g2o
          --set memory.budget_bytes=1000
  REGEX "6 vertices, 4 edges and [0-9]+ factor blocks need [0-9]+ bytes .* but memory.budget_bytes is 1000")
glossy_add_cli_test(glossy.posegraph_far_vertex functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> posegraph optimize ${GLOSSY_SLAM_TEST_DATA}/far_vertex.g2o --solver gn
          -o ${CMAKE_CURRENT_BINARY_DIR}/far_vertex.out.g2o
  REGEX "chi2 at the initial values is inf; factor [0-9]+ \\(vertex [12], vertex [23]\\)")
glossy_add_cli_test(glossy.posegraph_huge_information functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> posegraph optimize ${GLOSSY_SLAM_TEST_DATA}/huge_information.g2o
          --init chordal -o ${CMAKE_CURRENT_BINARY_DIR}/huge_information.out.g2o
  REGEX "weights of the factor between vertex 0 and vertex 1 are not finite")
glossy_add_cli_test(glossy.posegraph_disconnected functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> posegraph optimize ${GLOSSY_SLAM_TEST_DATA}/disconnected.g2o
  REGEX "vertex 20 is not connected through factors to a fixed vertex or a prior")
glossy_add_cli_test(glossy.unknown_verb functional EXIT 2 COMMAND $<TARGET_FILE:glossy> frobnicate)
if(GLOSSY_BENCH)  # the sanitizer build leaves the benchmark suites out
  glossy_add_cli_test(glossy.bench_alloc_runs functional
    COMMAND $<TARGET_FILE:glossy> bench alloc --benchmark_filter=alloc/arena_allocate
            --benchmark_min_time=0.01
    REGEX "alloc/arena_allocate/16")
endif()

glossy_add_gtest(NAME nav_tests LABEL unit
  SOURCES algorithms/nav/dead_reckoning_test.cpp support/gtest_main.cpp
  LIBS glossy_nav)

glossy_add_gtest(NAME geometry_tests LABEL unit
  SOURCES algorithms/geometry/se3_test.cpp support/gtest_main.cpp
  LIBS glossy_geometry)

glossy_add_gtest(NAME slam_system_tests LABEL system TIMEOUT 900
  SOURCES algorithms/slam/g2o_incremental_test.cpp support/gtest_main.cpp
  LIBS glossy_slam)

glossy_add_gtest(NAME slam_tests LABEL unit TIMEOUT 300
  SOURCES algorithms/slam/factors_test.cpp algorithms/slam/solver_test.cpp
          algorithms/slam/g2o_test.cpp algorithms/slam/solver_regression_test.cpp
          algorithms/slam/ordering_test.cpp algorithms/slam/robustness_test.cpp
          support/gtest_main.cpp
  LIBS glossy_slam)

glossy_add_gtest(NAME features_tests LABEL unit
  SOURCES algorithms/features/features_test.cpp algorithms/features/shot_test.cpp
          algorithms/features/harris_test.cpp
          support/gtest_main.cpp
  LIBS glossy_features)

glossy_add_gtest(NAME saliency_tests LABEL unit
  SOURCES algorithms/saliency/glossy_test.cpp algorithms/saliency/vocabulary_test.cpp
          support/gtest_main.cpp
  LIBS glossy_saliency)

glossy_add_gtest(NAME registration_tests LABEL unit
  SOURCES algorithms/registration/icp_test.cpp support/gtest_main.cpp
  LIBS glossy_registration)

glossy_add_gtest(NAME hal_tests LABEL unit
  SOURCES hal/hal_interfaces_test.cpp support/gtest_main.cpp
  LIBS glossy_hal)

# The backend contract (TYPED_TEST) against the simulator and replay (DDS: dds_tests below).
glossy_add_gtest(NAME hal_contract_tests LABEL functional
  SOURCES hal/hal_contract_test.cpp support/gtest_main.cpp
  LIBS glossy_hal_sim glossy_hal_replay glossy_config)

glossy_add_gtest(NAME world_tests LABEL unit
  SOURCES hal/sim/world_test.cpp support/gtest_main.cpp
  LIBS glossy_hal_sim)

glossy_add_gtest(NAME sim_tests LABEL functional
  SOURCES hal/sim/sim_test.cpp support/gtest_main.cpp
  LIBS glossy_hal_sim glossy_hal_replay glossy_config)

# A statistical check over a long simulated run (slow: system, not repeated under the sanitizers;
# sim_tests and hal_tests run the same simulator code there).
glossy_add_gtest(NAME sim_calibration_tests LABEL system TIMEOUT 300
  SOURCES hal/sim/sim_calibration_test.cpp support/gtest_main.cpp
  LIBS glossy_hal_sim glossy_nav glossy_submap glossy_hal_replay glossy_config)

# Logs are recorded from the simulator, so this runs it.
glossy_add_gtest(NAME replay_tests LABEL functional
  SOURCES hal/replay/log_test.cpp support/gtest_main.cpp
  LIBS glossy_hal_sim glossy_hal_replay glossy_config)

# The DDS message conversion as pure functions: no network namespace, no participant.
glossy_add_gtest(NAME dds_convert_tests LABEL unit
  SOURCES hal/dds/convert_test.cpp support/gtest_main.cpp
  LIBS glossy_hal_dds_internal)

# DdsHal against `glossy sim --dds`, inside a loopback-only network namespace (exit 77: skipped).
add_executable(dds_tests hal/dds/dds_test.cpp support/gtest_main.cpp)
glossy_target_warnings(dds_tests)
target_link_libraries(dds_tests PRIVATE glossy_firmware_app glossy_hal_dds glossy_hal_sim glossy_hal_replay glossy_config glossy_test_support
                      GTest::gtest nlohmann_json::nlohmann_json glossy_alloc_hook)
target_compile_definitions(dds_tests PRIVATE GLOSSY_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           GLOSSY_TOOL="$<TARGET_FILE:glossy>")
add_dependencies(dds_tests glossy)
foreach(t "Dds/HalContract/0.*:functional:120" "DdsConfig.*:functional:60"
          "DdsDelivery.TenHertz*:system:200" "DdsDelivery.Survives*:system:120")
  string(REPLACE ":" ";" parts "${t}")
  list(GET parts 0 filter)
  list(GET parts 1 label)
  list(GET parts 2 timeout)
  string(REGEX REPLACE "[^A-Za-z0-9]+" "_" name "dds.${filter}")
  add_test(NAME ${name} COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns_run.sh
           $<TARGET_FILE:dds_tests> --gtest_filter=${filter})
  set_tests_properties(${name} PROPERTIES LABELS ${label} TIMEOUT ${timeout} SKIP_RETURN_CODE 77)
endforeach()

# glossyd's two-process mission over DDS (the vehicle is `glossy sim --dds`), in the loopback-only
# namespace: 3 submaps at 2x (a 5 s deadline) with nothing dropped and every deadline met; a
# vehicle that restarts mid-mission, at 4x; and a burst of 10x the sensor rates into a sonar
# queue of 4; and a vehicle that publishes malformed samples, each refused for its reason (exit 77:
# skipped where no namespace can be made).
foreach(t "mission:3:2:plain" "mission_restart:4:4:restart" "mission_burst:3:10:burst"
        "mission_malformed:3:4:malformed")
  string(REPLACE ":" ";" parts "${t}")
  list(GET parts 0 name)
  list(GET parts 1 submaps)
  list(GET parts 2 scale)
  list(GET parts 3 mode)
  add_test(NAME dds.${name}
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns_run.sh
                   ${CMAKE_CURRENT_SOURCE_DIR}/firmware_app/dds_mission.sh $<TARGET_FILE:glossy>
                   $<TARGET_FILE:glossyd> ${CMAKE_BINARY_DIR}/dds-missions/${name} ${submaps}
                   ${scale} ${mode}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(dds.${name} PROPERTIES LABELS system TIMEOUT 180 SKIP_RETURN_CODE 77)
endforeach()

# libFuzzer targets, one per input parser (clang only: configure with CXX=clang++
# -DGLOSSY_FUZZ=ON). .ci/run seeds each from valid files and runs it for a bounded time.
if(GLOSSY_FUZZ)
  foreach(pair IN ITEMS log_reader:glossy_hal_replay config:glossy_config world:glossy_hal_sim
                        survey:glossy_hal_sim mesh:glossy_hal_sim cloud:glossy_features g2o:glossy_slam
                        vocabulary:glossy_saliency checkpoint:glossy_runtime
                        status_server:glossy_web)
    string(REPLACE ":" ";" pair "${pair}")
    list(GET pair 0 target)
    list(GET pair 1 library)
    add_executable(${target}_fuzz fuzz/${target}_fuzz.cpp)
    target_link_libraries(${target}_fuzz PRIVATE ${library})
    target_compile_options(${target}_fuzz PRIVATE -fsanitize=fuzzer)
    target_link_options(${target}_fuzz PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# glossy sim and glossy log as an operator runs them.
glossy_add_cli_test(glossy.sim_record functional
  COMMAND $<TARGET_FILE:glossy> sim --survey lawnmower --duration 5 --record ${CMAKE_CURRENT_BINARY_DIR}/cli_sim.log
  REGEX "\"sonar\":\\{\"delivered\":50,\"rejected\":0,\"missed\":0\\}.*\"records\":")
set_tests_properties(glossy.sim_record PROPERTIES FIXTURES_SETUP cli_sim_log)
glossy_add_cli_test(glossy.log_info functional
  COMMAND $<TARGET_FILE:glossy> log info ${CMAKE_CURRENT_BINARY_DIR}/cli_sim.log
  REGEX "\"source\":\"sim\".*\"sonar\":50,.*\"true_scan\":50.*\"error\":null")
glossy_add_cli_test(glossy.log_export functional
  COMMAND $<TARGET_FILE:glossy> log export ${CMAKE_CURRENT_BINARY_DIR}/cli_sim.log -o ${CMAKE_CURRENT_BINARY_DIR}/cli_sim_csv
  REGEX "\"complete\":true")
set_tests_properties(glossy.log_info glossy.log_export PROPERTIES FIXTURES_REQUIRED cli_sim_log)
glossy_add_cli_test(glossy.log_info_foreign functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> log info config/default.json REGEX "config/default.json: byte 0: not a Glossy log")
glossy_add_cli_test(glossy.sim_missing_world functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> sim --world /nonexistent/w.json REGEX "/nonexistent/w.json: cannot open world file")
glossy_add_cli_test(glossy.sim_bad_duration functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> sim --duration -3 REGEX "--duration needs seconds")
glossy_add_cli_test(glossy.sim_dds_needs_loopback_config functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> sim --dds --set hal.dds_config_file=\"\" REGEX "refusing to start a participant")

glossy_add_gtest(NAME submap_tests LABEL functional
  SOURCES algorithms/submap/submap_builder_test.cpp support/gtest_main.cpp
  LIBS glossy_submap glossy_hal_sim glossy_hal_replay glossy_config)

# A vocabulary trained from a recorded survey log (issue 5: glossy vocab build LOG...).
glossy_add_cli_test(glossy.sim_survey_for_vocab functional
  COMMAND $<TARGET_FILE:glossy> sim --survey lawnmower --seed 2 --duration 120 --record ${CMAKE_CURRENT_BINARY_DIR}/cli_vocab.log
  REGEX "\"sonar\":\\{\"delivered\":1200,")
set_tests_properties(glossy.sim_survey_for_vocab PROPERTIES FIXTURES_SETUP cli_vocab_log)
glossy_add_cli_test(glossy.vocab_build_from_log functional
  COMMAND $<TARGET_FILE:glossy> vocab build ${CMAKE_CURRENT_BINARY_DIR}/cli_vocab.log --words 10 --harris-threshold 1e-6 -o ${CMAKE_CURRENT_BINARY_DIR}/cli_vocab.bin
  REGEX "\"submaps\":11,\"descriptors\":[1-9][0-9]+,\"words\":10")
set_tests_properties(glossy.vocab_build_from_log PROPERTIES FIXTURES_REQUIRED cli_vocab_log)

glossy_add_gtest(NAME mapping_tests LABEL functional
  SOURCES algorithms/mapping/mapping_test.cpp support/gtest_main.cpp
  LIBS glossy_mapping glossy_hal_sim glossy_hal_replay glossy_config)

glossy_add_gtest(NAME planning_tests LABEL functional TIMEOUT 300
  SOURCES algorithms/planning/planning_test.cpp support/gtest_main.cpp
  LIBS glossy_planning glossy_hal_sim glossy_config)

# glossy map on a recorded survey (issue 6).
glossy_add_cli_test(glossy.map_from_log functional
  COMMAND $<TARGET_FILE:glossy> map ${CMAKE_CURRENT_BINARY_DIR}/cli_vocab.log --poses true --out ${CMAKE_CURRENT_BINARY_DIR}/cli_map
  REGEX "\"submaps\":12,\"scans\":1200,.*\"occupied\":[1-9][0-9]+.*\"out_of_volume\":0,.*\"complete\":true")
set_tests_properties(glossy.map_from_log PROPERTIES FIXTURES_REQUIRED cli_vocab_log)
glossy_add_cli_test(glossy.map_bad_poses functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> map x.log --poses gps --out /tmp REGEX "--poses is deadreckoning or true")
glossy_add_cli_test(glossy.map_foreign_file functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> map config/default.json --out ${CMAKE_CURRENT_BINARY_DIR}/cli_map_bad
  REGEX "config/default.json: byte 0: not a Glossy log")

glossy_add_gtest(NAME io_tests LABEL unit
  SOURCES io/io_test.cpp io/ply_test.cpp support/gtest_main.cpp
  LIBS glossy_io)

# Issue 17: hostile configuration files are located errors (exit 1), never a signal.
glossy_add_cli_test(glossyd.config_deep_nesting functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --config tests/data/hostile/deep_nesting.json
  REGEX "deep_nesting.json:1:65: JSON nested deeper than 64 levels")
glossy_add_cli_test(glossy.config_number_overflow functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> config check --config tests/data/hostile/number_overflow.json
  REGEX "number_overflow.json:1:[0-9]+: invalid JSON: number overflow parsing '1e999'")
glossy_add_cli_test(glossy.config_duplicate_key functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> config check --config tests/data/hostile/duplicate_key.json
  REGEX "duplicate key \"seed\" in the object at .hal")
glossy_add_cli_test(glossy.config_device functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> config check --config /dev/zero
  REGEX "/dev/zero: is a character device, not a configuration file")

# The dependency direction of docs/ARCHITECTURE.md §2: no library includes a layer above it.
add_test(NAME layers.check COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
         -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)
set_tests_properties(layers.check PROPERTIES LABELS unit TIMEOUT 60)

# Hostile inputs (issue 17): logs crafted with the log-format writer and the Recorder by
# replay_tests (HostileLog.WriteLogsForTheCliTests), read as an operator would.
set(GLOSSY_HOSTILE_LOGS ${CMAKE_CURRENT_BINARY_DIR}/hostile_logs)
glossy_add_cli_test(glossy.hostile_logs functional
  COMMAND ${CMAKE_COMMAND} -E env GLOSSY_HOSTILE_LOG_DIR=${GLOSSY_HOSTILE_LOGS}
          $<TARGET_FILE:replay_tests> --gtest_filter=HostileLog.WriteLogsForTheCliTests
  REGEX "\\[  PASSED  \\] 1 test")
set_tests_properties(glossy.hostile_logs PROPERTIES FIXTURES_SETUP cli_hostile_logs)
glossy_add_cli_test(glossy.log_info_bad_boolean functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> log info ${GLOSSY_HOSTILE_LOGS}/bad_bool.log
  REGEX "\"by_type\":\\{\"depth\":1\\}.*\"error\":\"[^\"]*bad_bool.log: byte 64: status payload is malformed")
glossy_add_cli_test(glossy.log_info_97_beams functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> log info ${GLOSSY_HOSTILE_LOGS}/beams97.log
  REGEX "\"error\":\"[^\"]*beams97.log: byte 64: sonar payload is malformed")
glossy_add_cli_test(glossy.log_export_bad_boolean functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> log export ${GLOSSY_HOSTILE_LOGS}/bad_bool.log -o ${GLOSSY_HOSTILE_LOGS}/bad_bool_csv
  REGEX "\"records\":1,\"complete\":false\\}.*bad_bool.log: byte 64: status payload is malformed")
glossy_add_cli_test(glossy.map_every_scan_rejected functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> map ${GLOSSY_HOSTILE_LOGS}/absurd_fan.log --out ${GLOSSY_HOSTILE_LOGS}/absurd_fan_map
  REGEX "absurd_fan.log: no sonar scan to map: 30 read, 30 rejected, 0 without a dead-reckoning pose; rejected: sonar 30 \\(out_of_range 30\\)")
glossy_add_cli_test(glossy.map_nan_truth functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> map ${GLOSSY_HOSTILE_LOGS}/nan_truth.log --poses true --out ${GLOSSY_HOSTILE_LOGS}/nan_truth_map
  REGEX "no sonar scan to map: 20 read, 0 rejected, 20 without a true pose; rejected: true_pose 20 \\(non_finite 20\\); true_scan 20 \\(non_finite 20\\)")
set_tests_properties(glossy.log_info_bad_boolean glossy.log_info_97_beams glossy.log_export_bad_boolean
  glossy.map_every_scan_rejected glossy.map_nan_truth PROPERTIES FIXTURES_REQUIRED cli_hostile_logs)
glossy_add_cli_test(glossy.log_info_directory functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> log info ${CMAKE_CURRENT_BINARY_DIR}
  REGEX "\"error\":\"[^\"]*: is a directory, not a log file\"")
glossy_add_cli_test(glossy.map_directory functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> map ${CMAKE_CURRENT_BINARY_DIR} --out ${CMAKE_CURRENT_BINARY_DIR}/cli_map_dir
  REGEX "glossy map: [^\n]*: is a directory, not a log file")
# glossy map sizes its memory from the configuration and refuses a plan over memory.budget_bytes
# before reading the log (it took 7.5 GB at 0.01 m before; a ±10 km volume aborted).
glossy_add_cli_test(glossy.map_fine_voxels_over_budget functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> map ${CMAKE_CURRENT_BINARY_DIR}/cli_sim.log --poses true
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli_map_fine --set map.voxel_resolution_m=0.01
  REGEX "refusing to map [^\n]*cli_sim.log: memory plan needs [0-9]+ bytes \\([0-9.]+ GiB\\) but memory.budget_bytes is 268435456; largest: map.octree [0-9.]+ GiB, map.global")
glossy_add_cli_test(glossy.map_huge_volume_over_budget functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> map ${CMAKE_CURRENT_BINARY_DIR}/cli_sim.log --poses true
          --out ${CMAKE_CURRENT_BINARY_DIR}/cli_map_huge --set map.voxel_resolution_m=0.5
          --set map.volume_min_m=[-10000,-10000,-10000] --set map.volume_max_m=[10000,10000,10000]
  REGEX "memory plan needs [0-9]+ bytes \\([0-9.]+ PiB\\) but memory.budget_bytes is 268435456")
set_tests_properties(glossy.map_fine_voxels_over_budget glossy.map_huge_volume_over_budget
  PROPERTIES FIXTURES_REQUIRED cli_sim_log)

# Issue 17, clouds and meshes: files that are no regular file, numbers that are not what the
# program uses, faces beyond the limit, and survey coordinates (inputs written at configure time).
set(cli_geometry ${CMAKE_CURRENT_BINARY_DIR}/cli_geometry)
file(MAKE_DIRECTORY ${cli_geometry}/dir.pcd)
set(face65 "")
foreach(k RANGE 64)
  math(EXPR v "${k} % 3")
  string(APPEND face65 " ${v}")
endforeach()
file(WRITE ${cli_geometry}/long_face.ply "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
     "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
     "end_header\n0 0 0\n1 0 0\n0 1 0\n65${face65}\n")
file(WRITE ${cli_geometry}/long_face.obj "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2 3 1 2\n")
foreach(mesh long_face.ply long_face.obj)
  file(WRITE ${cli_geometry}/${mesh}.json "{\"bounds\": {\"min\": [-5, -5, -5], \"max\": [5, 5, 5]}, \"start\": {\"position\": [0, 0, 3]},\n"
       " \"objects\": [{\"type\": \"mesh\", \"file\": \"${mesh}\"}]}\n")
endforeach()
# A 16 x 16 bowl at 10 km (UTM-like; ascii F 8, exact in centimetres) and the same bowl 2 cm
# further north.
foreach(name target source)
  set(text "FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 256\nHEIGHT 1\nDATA ascii\n")
  foreach(i RANGE 15)
    foreach(j RANGE 15)
      math(EXPR x "1000000 + 5 * ${i}")
      if(name STREQUAL "source")
        math(EXPR x "${x} + 2")
      endif()
      math(EXPR y "700000 + 5 * ${j}")
      math(EXPR z "100 + ((${i} - 7) * (${i} - 7) + 3 * (${j} - 8) * (${j} - 8)) / 2")
      foreach(c x y z)
        string(LENGTH "${${c}}" n)
        math(EXPR n "${n} - 2")
        string(SUBSTRING "${${c}}" 0 ${n} whole)
        string(SUBSTRING "${${c}}" ${n} 2 cents)
        set(${c} "${whole}.${cents}")
      endforeach()
      string(APPEND text "${x} ${y} ${z}\n")
    endforeach()
  endforeach()
  file(WRITE ${cli_geometry}/utm_${name}.pcd "${text}")
endforeach()
set(radii --normal-radius 0.1 --shot-radius 0.1 --harris-radius 0.1 --harris-threshold 0)
glossy_add_cli_test(glossy.features_directory functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> features ${cli_geometry}/dir.pcd ${radii} -o ${cli_geometry}/out
  REGEX "dir.pcd: is a directory, not a point-cloud file")
glossy_add_cli_test(glossy.icp_directory functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> icp ${cli_geometry}/dir.pcd ${cli_geometry}/utm_target.pcd
  REGEX "glossy icp: [^\n]*dir.pcd: is a directory, not a point-cloud file")
glossy_add_cli_test(glossy.vocab_build_directory functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> vocab build ${cli_geometry}/dir.pcd --words 2 -o ${cli_geometry}/v.bin
  REGEX "dir.pcd: is a directory, not a log or point-cloud file")
glossy_add_cli_test(glossy.features_radius_inf_as_float functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> features x.pcd --normal-radius 1e300 --shot-radius 0.1
          --harris-radius 0.1 --harris-threshold 0 -o x
  REGEX "--normal-radius needs a number in \\(0, 10000\\], not '1e300'")
glossy_add_cli_test(glossy.features_threshold_inf_as_float functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> features x.pcd --normal-radius 0.1 --shot-radius 0.1
          --harris-radius 0.1 --harris-threshold -1e39 -o x
  REGEX "--harris-threshold needs a finite number, not '-1e39'")
glossy_add_cli_test(glossy.icp_max_iter_not_integer functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> icp a.pcd b.pcd --max-iter 0.5
  REGEX "--max-iter needs an integer in \\[1, 1000000\\], not '0.5'")
glossy_add_cli_test(glossy.icp_max_corr_inf_as_float functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> icp a.pcd b.pcd --max-corr 1e39
  REGEX "--max-corr needs a number in \\(0, 10000\\], not '1e39'")
glossy_add_cli_test(glossy.vocab_words_not_integer functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> vocab build a.pcd --words 2.5 -o x
  REGEX "--words needs an integer in \\[2, 100000\\], not '2.5'")
glossy_add_cli_test(glossy.sim_seed_not_integer functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> sim --seed 1.5
  REGEX "--seed needs a non-negative integer in \\[0, 18446744073709551615\\], not '1.5'")
glossy_add_cli_test(glossy.sim_ply_face_too_long functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> sim --world ${cli_geometry}/long_face.ply.json --duration 1
  REGEX "objects\\[0\\].file: [^\n]*long_face.ply:13: face 0 has 65 vertices \\(at most 64 allowed\\)")
glossy_add_cli_test(glossy.sim_obj_face_too_long functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> sim --world ${cli_geometry}/long_face.obj.json --duration 1
  REGEX "objects\\[0\\].file: [^\n]*long_face.obj:4: face has more than 64 vertices")
# The 2 cm shift at 10 km: recovered (translation -0.02 m in the files' coordinates), not degenerate.
glossy_add_cli_test(glossy.icp_utm_offset functional
  COMMAND $<TARGET_FILE:glossy> icp ${cli_geometry}/utm_source.pcd ${cli_geometry}/utm_target.pcd
          --max-corr 0.1
  REGEX "\"transform\":\\[[^,]+,[^,]+,[^,]+,-0\\.0(199|200)[0-9]*,.*\"converged\":true,\"degenerate\":false,.*\"origin_m\":\\[10000,7000,[0-9]+\\]")

# The tree is clang-formatted (.clang-format); an unformatted change fails here.
add_test(NAME format.check COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_format.sh)
set_tests_properties(format.check PROPERTIES LABELS unit TIMEOUT 120)

# The mission pipeline (issue 12): loop closures, Algorithm 1, evaluation, whole missions.
glossy_add_gtest(NAME loop_closure_tests LABEL functional TIMEOUT 300
  SOURCES algorithms/mission/loop_closure_test.cpp support/gtest_main.cpp
  LIBS glossy_mission glossy_hal_sim glossy_config)
glossy_add_gtest(NAME policy_tests LABEL functional TIMEOUT 300
  SOURCES algorithms/policy/policy_test.cpp support/gtest_main.cpp
  LIBS glossy_policy glossy_hal_sim glossy_config)
glossy_add_gtest(NAME evaluation_tests LABEL unit
  SOURCES firmware_app/evaluation_test.cpp support/gtest_main.cpp
  LIBS glossy_firmware_app)
include(missions.cmake)
include(web.cmake)
glossy_add_gtest(NAME pipeline_tests LABEL functional TIMEOUT 300
  SOURCES algorithms/mission/pipeline_test.cpp support/gtest_main.cpp
  LIBS glossy_mission glossy_hal_sim glossy_hal_replay glossy_config)
include(vocab_cli.cmake)

# glossy eval (issue 15): its statistics, metrics and results.csv as pure functions, and a small
# evaluation end to end.
glossy_add_gtest(NAME eval_tests LABEL unit
  SOURCES tools/eval_test.cpp support/gtest_main.cpp
  LIBS glossy_tools_eval)
include(eval_cli.cmake)
