# SPDX-License-Identifier: MIT
# Whole missions (issue 12): glossyd flies the simulator in lockstep; check scripts read their
# outputs (tests/firmware_app/mission_check.cmake). Label system: slow, end to end, not run under
# the sanitizers. Each mission is a fixture its checks require, so a mission runs once however
# many checks read it.
set(glossy_mission_dir ${CMAKE_BINARY_DIR}/missions)

# glossy_add_mission(NAME WORLD METHOD SEED SUBMAPS [glossyd options...]): mission.run.NAME
# writes missions/NAME. The status server runs as in flight, on a free port (missions run side by
# side).
function(glossy_add_mission name world method seed submaps)
  add_test(NAME mission.run.${name}
           COMMAND $<TARGET_FILE:glossyd> --hal sim --world ${world} --method ${method}
                   --seed ${seed} --submaps ${submaps} --quiet --out ${glossy_mission_dir}/${name}
                   --set web.port=0 ${ARGN}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(mission.run.${name} PROPERTIES LABELS system TIMEOUT 900
                       FIXTURES_SETUP mission_${name})
endfunction()

# glossy_add_mission_check(NAME MODE MISSIONS... [VARS k=v...]).
function(glossy_add_mission_check name mode)
  cmake_parse_arguments(M "" "" "MISSIONS;VARS" ${ARGN})
  set(dirs "")
  set(fixtures "")
  foreach(m IN LISTS M_MISSIONS)
    list(APPEND dirs ${glossy_mission_dir}/${m})
    list(APPEND fixtures mission_${m})
  endforeach()
  string(REPLACE ";" "|" dirs "${dirs}")
  set(vars "")
  foreach(v IN LISTS M_VARS)
    list(APPEND vars -D${v})
  endforeach()
  add_test(NAME mission.check.${name}
           COMMAND ${CMAKE_COMMAND} -DMODE=${mode} -DDIRS=${dirs} ${vars}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/firmware_app/mission_check.cmake)
  set_tests_properties(mission.check.${name} PROPERTIES LABELS system TIMEOUT 60
                       FIXTURES_REQUIRED "${fixtures}")
endfunction()

set(tank config/worlds/tank.json)
set(harbour config/worlds/harbour.json)

# The paper's comparison in the tank, seed 1, 25 submaps: ours revisits, accepts at least 5 loop
# closures and ends with a lower cloud-to-cloud error and a lower final U_r than dead reckoning.
glossy_add_mission(tank_ours_1 ${tank} ours 1 25)
glossy_add_mission(tank_dead_reckoning_1 ${tank} dead_reckoning 1 25)
glossy_add_mission_check(ours_beats_dead_reckoning compare
  MISSIONS tank_ours_1 tank_dead_reckoning_1 VARS MIN_LOOPS=5)
# Over seeds 1-5 of ours and random_revisit in the tank, 25 submaps each, at least 95 % of the
# accepted loop closures are correct (0.1 m and 2 degrees against the truth).
glossy_add_mission(tank_random_revisit_1 ${tank} random_revisit 1 25)
set(correct_missions tank_ours_1 tank_random_revisit_1)
foreach(seed 2 3 4 5)
  foreach(method ours random_revisit)
    glossy_add_mission(tank_${method}_${seed} ${tank} ${method} ${seed} 25)
    list(APPEND correct_missions tank_${method}_${seed})
  endforeach()
endforeach()
glossy_add_mission_check(loop_closures_correct correct MISSIONS ${correct_missions})
# The front end's cost per scan does not grow with the mission: 25 submaps for certain (the
# planner never declares exploration complete with a minimum gain of 0).
glossy_add_mission(tank_ours_2_long ${tank} ours 2 25 --set planner.nbv_min_gain=0)
glossy_add_mission_check(per_scan_time_flat scaling MISSIONS tank_ours_2_long)

# Reproducible: the same (configuration, world, seed) twice (lockstep, the default, and asked for).
glossy_add_mission(tank_ours_7_a ${tank} ours 7 6 --record ${glossy_mission_dir}/tank_ours_7_a.log)
glossy_add_mission(tank_ours_7_b ${tank} ours 7 6 --lockstep)
glossy_add_mission_check(reproducible identical MISSIONS tank_ours_7_a tank_ours_7_b)
# The HAL thread in lockstep (the default) gives the mission of the single-threaded reference.
glossy_add_mission(tank_ours_7_single ${tank} ours 7 6 --single-thread)
glossy_add_mission_check(threads_identical identical MISSIONS tank_ours_7_a tank_ours_7_single)

# A back end that cannot keep up (issue 13): the simulator paced at 200x its real time gives
# the back end 50 ms per submap, less than it needs; the front end goes on taking every sample,
# the overruns are counted, the policy holds, and submaps that find the hand-over full are
# refused and counted.
glossy_add_mission(tank_ours_7_behind ${tank} ours 7 8 --time-scale 200)
# Alone: at 200x the front end keeps up with the sensors only when it has a core of its own (the
# check failed once in a parallel ctest, not again in three runs beside one other mission).
set_tests_properties(mission.run.tank_ours_7_behind PROPERTIES RUN_SERIAL TRUE)
glossy_add_mission_check(back_end_behind behind MISSIONS tank_ours_7_behind)

# Replay (issue 13): the recorded mission flown again from its log gives the same events, graph
# and metrics, and sends the log's commands; another method on the same log is told apart.
set(replay_log ${glossy_mission_dir}/tank_ours_7_a.log)
add_test(NAME mission.run.tank_ours_7_replay
         COMMAND $<TARGET_FILE:glossyd> --hal replay ${replay_log} --world ${tank} --method ours
                 --seed 7 --submaps 6 --quiet --out ${glossy_mission_dir}/tank_ours_7_replay
                 --set web.port=0
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(mission.run.tank_ours_7_replay PROPERTIES LABELS system TIMEOUT 900
                     FIXTURES_REQUIRED mission_tank_ours_7_a FIXTURES_SETUP mission_tank_ours_7_replay)
glossy_add_mission_check(replay_identical identical MISSIONS tank_ours_7_a tank_ours_7_replay)
glossy_add_mission_check(replay_commands replayed MISSIONS tank_ours_7_replay)
glossy_add_cli_test(glossyd.replay_other_method system
  COMMAND $<TARGET_FILE:glossyd> --hal replay ${replay_log} --seed 7 --submaps 6 --quiet
          --set planner.depth_margin_m=0.7 --set web.enabled=false
          --out ${glossy_mission_dir}/tank_7_replay_other
  REGEX "warning: [^\n]*tank_ours_7_a.log was recorded with configuration [0-9a-f]+, this replay's is [0-9a-f]+.*replay: [1-9][0-9]* of [0-9]+ commands sent differ from the log; command [0-9]+: \\(id [0-9]+\\) .*\"commands_differing\":[1-9]")
set_tests_properties(glossyd.replay_other_method PROPERTIES FIXTURES_REQUIRED mission_tank_ours_7_a)
# Crash safety: a paced replay and a lockstep simulator mission SIGKILLed after 3 submaps, then
# `glossyd --resume`: the outputs of the uninterrupted mission; and every refusal by its cause.
add_test(NAME mission.resume
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/firmware_app/resume_test.sh $<TARGET_FILE:glossyd>
                 ${replay_log} ${glossy_mission_dir}/tank_ours_7_a ${glossy_mission_dir}/resume
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(mission.resume PROPERTIES LABELS system TIMEOUT 300
                     FIXTURES_REQUIRED mission_tank_ours_7_a)
# Sensor faults (issue 16): a 20 s DVL dropout and later 10 s of malformed samples, and then every
# other fault in one mission, each
# against tank_ours_1 (the same mission until the first fault): the mission completes, dead
# reckoning holds and says so, Ψ (and so U_r) grows with the hold, and the rest is counted.
glossy_add_mission(tank_ours_1_dvl ${tank} ours 1 8
  --set hal.sim.faults=\"dvl_dropout:30:20,malformed:60:10\")
glossy_add_mission(tank_ours_1_faults ${tank} ours 1 12
  --set hal.sim.faults=\"ahrs_spike:20:10,depth_frozen:40:15,sonar_blackout:60:10,time_jump:75:0:3,out_of_order:85:5,duplicate:95:5,dvl_lost_lock:105:15\")
foreach(f "dvl:dvl_dropout,malformed" "faults:ahrs_spike,depth_frozen,sonar_blackout,time_jump,out_of_order,duplicate,dvl_lost_lock")
  string(REPLACE ":" ";" parts "${f}")
  list(GET parts 0 name)
  list(GET parts 1 kinds)
  add_test(NAME mission.check.faults_${name}
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/firmware_app/fault_check.py
                   ${glossy_mission_dir}/tank_ours_1_${name} ${glossy_mission_dir}/tank_ours_1)
  set_tests_properties(mission.check.faults_${name} PROPERTIES LABELS system TIMEOUT 60
                       ENVIRONMENT "FAULT_KINDS=${kinds}"
                       FIXTURES_REQUIRED "mission_tank_ours_1_${name};mission_tank_ours_1")
endforeach()

# SIGINT in a lockstep mission and SIGTERM in a paced one whose back end is behind: the stage
# under way finishes, every output is written, exit 0 with end "signal".
add_test(NAME mission.signal
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/firmware_app/signal_test.sh $<TARGET_FILE:glossyd>
                 ${glossy_mission_dir}/signal
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(mission.signal PROPERTIES LABELS system TIMEOUT 300)
# A log cut in the middle of a record: the good prefix is flown, the error names the file and
# the byte, the outputs are written.
set(cut_log ${glossy_mission_dir}/tank_ours_7_cut.log)
glossy_add_cli_test(glossyd.replay_cut_log system
  COMMAND sh -c "head -c 300007 ${replay_log} > ${cut_log} && exec $<TARGET_FILE:glossyd> --hal replay ${cut_log} --seed 7 --submaps 6 --quiet --set web.enabled=false --out ${glossy_mission_dir}/tank_7_replay_cut"
  REGEX "\"end\":\"log_error\".*tank_ours_7_cut.log: byte [0-9]+: truncated [a-z_]+ record [^\n]*ending the mission")
set_tests_properties(glossyd.replay_cut_log PROPERTIES FIXTURES_REQUIRED mission_tank_ours_7_a)

# Every method completes in the tank and in the harbour without a collision and without a heap
# allocation on the per-scan path.
set(safe_missions ${correct_missions} tank_dead_reckoning_1)
glossy_add_mission(tank_no_revisit_1 ${tank} no_revisit 1 10)
list(APPEND safe_missions tank_no_revisit_1)
foreach(method ours no_revisit random_revisit dead_reckoning)
  glossy_add_mission(harbour_${method}_1 ${harbour} ${method} 1 10)
  list(APPEND safe_missions harbour_${method}_1)
endforeach()
glossy_add_mission_check(no_collisions safe MISSIONS ${safe_missions} VARS MIN_SUBMAPS=5)

# glossyd's mission options as an operator mistypes them.
glossy_add_cli_test(glossyd.mission_bad_method functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --method best --out ${glossy_mission_dir}/bad_method
  REGEX "policy.method: expected one of ours, no_revisit, random_revisit, dead_reckoning")
glossy_add_cli_test(glossyd.mission_missing_world functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --world nowhere.json --out ${glossy_mission_dir}/missing_world
  REGEX "nowhere.json")
# A world larger than the map volume is flown, and the operator is told it is explored only
# within the volume.
glossy_add_cli_test(glossyd.world_beyond_map_volume functional
  COMMAND $<TARGET_FILE:glossyd> --world tests/data/worlds/channel.json --submaps 1 --quiet
          --set web.enabled=false --out ${glossy_mission_dir}/world_beyond_volume
  REGEX "\"submaps\":1,.*warning: tests/data/worlds/channel.json reaches beyond the map volume \\(\\[-51, -8, -0.5\\] to \\[51, 8, 4.5\\] against map.volume_min_m \\[-5, -5, -0.5\\], map.volume_max_m \\[5, 5, 3.25\\]\\): only the volume is mapped and explored")
glossy_add_cli_test(glossyd.mission_unknown_hal functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --hal moon --out ${glossy_mission_dir}/moon
  REGEX "hal.backend: expected one of sim, replay, dds")
# The backend from the configuration as well as the flags, its errors naming the field.
glossy_add_cli_test(glossyd.config_replay_needs_log functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --set hal.backend=\"replay\" --out ${glossy_mission_dir}/cfg_replay
  REGEX "hal.replay_file: must name a log when hal.backend is \"replay\"")
glossy_add_cli_test(glossyd.config_replay_log_missing functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --set hal.backend=\"replay\" --set hal.replay_file=\"/nonexistent.log\"
          --set web.enabled=false --out ${glossy_mission_dir}/cfg_replay_missing
  REGEX "/nonexistent.log")
glossy_add_cli_test(glossyd.lockstep_or_paced functional EXIT 2
  COMMAND $<TARGET_FILE:glossyd> --lockstep --time-scale 2 --out ${glossy_mission_dir}/lockstep_paced
  REGEX "--lockstep steps the mission by its samples; --realtime and --time-scale pace it")
glossy_add_cli_test(glossyd.lockstep_not_dds functional EXIT 2
  COMMAND $<TARGET_FILE:glossyd> --lockstep --hal dds --set web.enabled=false
          --out ${glossy_mission_dir}/lockstep_dds
  REGEX "--lockstep: the vehicle over DDS \\(hal.backend dds\\) delivers at its own pace")
glossy_add_cli_test(glossyd.replay_needs_log functional EXIT 2
  COMMAND $<TARGET_FILE:glossyd> --hal replay --out ${glossy_mission_dir}/replay_no_log
  REGEX "--hal replay needs the log to replay")
glossy_add_cli_test(glossyd.replay_not_a_log functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --hal replay config/default.json --set web.enabled=false
          --out ${glossy_mission_dir}/replay_not_a_log
  REGEX "config/default.json: [^\n]*magic")
glossy_add_cli_test(glossyd.replay_missing_log functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --hal replay /nonexistent.log --set web.enabled=false
          --out ${glossy_mission_dir}/replay_missing_log
  REGEX "/nonexistent.log")
glossy_add_cli_test(glossyd.record_needs_mission functional EXIT 2
  COMMAND $<TARGET_FILE:glossyd> --record ${glossy_mission_dir}/no_mission.log
  REGEX "--record needs a mission \\(--out DIR\\)")
glossy_add_cli_test(glossyd.record_cannot_open functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --record /nonexistent/dir/x.log --set web.enabled=false
          --out ${glossy_mission_dir}/record_cannot_open
  REGEX "--record: [^\n]*/nonexistent/dir/x.log")
glossy_add_cli_test(glossyd.mission_missing_value functional EXIT 2
  COMMAND $<TARGET_FILE:glossyd> --submaps REGEX "--submaps needs a value")
glossy_add_cli_test(glossyd.mission_too_many_submaps functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --submaps 500 --out ${glossy_mission_dir}/too_many
  REGEX "mission.submaps: exceeds capacities.max_submaps")

# The pacing and status options as an operator mistypes them, and a status server that cannot
# bind (an address this machine does not have: refused before the mission, nothing sent).
glossy_add_cli_test(glossyd.time_scale_zero functional EXIT 2
  COMMAND $<TARGET_FILE:glossyd> --time-scale 0 --out ${glossy_mission_dir}/scale_zero
  REGEX "--time-scale needs a number in \\[0.001, 1000\\]")
glossy_add_cli_test(glossyd.linger_negative functional EXIT 2
  COMMAND $<TARGET_FILE:glossyd> --linger -1 --out ${glossy_mission_dir}/linger REGEX "--linger")
glossy_add_cli_test(glossyd.web_cannot_bind functional EXIT 1
  COMMAND $<TARGET_FILE:glossyd> --submaps 1 --out ${glossy_mission_dir}/cannot_bind
          --set web.bind_address=192.0.2.1 --set web.port=0
  REGEX "status server: cannot listen on 192.0.2.1:0")

# Capacities set small on purpose (issue 16; docs/reliability.md, "Capacities"): each mission
# degrades by its rule, says so in metrics.json's capacities (and the status), and is the clean
# tank_ours_1 until the capacity first matters. A Cholesky factor too small for the fill of
# submap 14's and 15's closures (6) refuses them and goes on (44 blocks run out at submap 16,
# 52 refuse only at 15: measured with partial closures and D(Σ_allow) = 0.001, so re-measure
# when the mission changes); one too small for the chain ends the mission cleanly
# (capacity_exhausted) with its outputs; no room for loop closures refuses them; a small keypoint
# capacity keeps the strongest.
glossy_add_mission(tank_ours_1_blocks ${tank} ours 1 16 --set capacities.max_factor_blocks=48)
glossy_add_mission(tank_ours_1_chain ${tank} ours 1 12 --set capacities.max_factor_blocks=5)
glossy_add_mission(tank_ours_1_closures ${tank} ours 1 16 --set capacities.max_loop_closures=0)
glossy_add_mission(tank_ours_1_keypoints ${tank} ours 1 16
  --set capacities.max_keypoints_per_submap=250)
foreach(c "blocks:factor_blocks:submaps:tank_ours_1" "chain:factor_blocks:capacity_exhausted:"
          "closures:loop_closures:submaps:tank_ours_1"
          "keypoints:keypoints_per_submap:submaps:tank_ours_1")
  string(REPLACE ":" ";" parts "${c}")
  list(GET parts 0 name)
  list(GET parts 1 capacity)
  list(GET parts 2 end)
  list(LENGTH parts n)
  set(clean "")
  set(fixtures mission_tank_ours_1_${name})
  if(n GREATER 3)
    list(GET parts 3 clean_name)
    if(clean_name)
      set(clean ${glossy_mission_dir}/${clean_name})
      list(APPEND fixtures mission_${clean_name})
    endif()
  endif()
  add_test(NAME mission.check.capacity_${name}
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/firmware_app/capacity_check.py
                   ${glossy_mission_dir}/tank_ours_1_${name} ${capacity} ${end} ${clean})
  set_tests_properties(mission.check.capacity_${name} PROPERTIES LABELS system TIMEOUT 60
                       FIXTURES_REQUIRED "${fixtures}")
endforeach()

# A long mission in a larger world (issue 16): 200 submaps in tests/data/worlds/channel.json (a
# 100 x 14 m harbour channel, 4 m deep) with the map volume set to the world's bounds and the
# budget to its plan; 200 for certain (no exploration complete with a minimum gain of 0). Its
# resident memory stays within the plan, the per-scan path allocates nothing, and back-end time
# per submap does not grow faster than linearly (tests/firmware_app/long_mission_check.py prints
# the curve for docs/reliability.md).
glossy_add_mission(channel_ours_1_long tests/data/worlds/channel.json ours 1 200
  --set "map.volume_min_m=[-51,-8,-0.5]" --set "map.volume_max_m=[51,8,4.5]"
  --set planner.nbv_min_gain=0 --set memory.budget_bytes=805306368)
# Alone: the check compares its back-end times over the mission, which other tests would skew.
set_tests_properties(mission.run.channel_ours_1_long PROPERTIES RUN_SERIAL TRUE)
add_test(NAME mission.check.long_mission
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/firmware_app/long_mission_check.py
                 ${glossy_mission_dir}/channel_ours_1_long 200)
set_tests_properties(mission.check.long_mission PROPERTIES LABELS system TIMEOUT 60
                     FIXTURES_REQUIRED mission_channel_ours_1_long)
