# SPDX-License-Identifier: MIT
# Whole missions (issue 12): glossyd flies the simulator in lockstep; check scripts read their
# outputs (tests/firmware_app/mission_check.cmake). Label system: slow, end to end, not run under
# the sanitizers. Each mission is a fixture its checks require, so a mission runs once however
# many checks read it.
set(glossy_mission_dir ${CMAKE_BINARY_DIR}/missions)

# glossy_add_mission(NAME WORLD METHOD SEED SUBMAPS): mission.run.NAME writes missions/NAME.
function(glossy_add_mission name world method seed submaps)
  add_test(NAME mission.run.${name}
           COMMAND $<TARGET_FILE:glossyd> --hal sim --world ${world} --method ${method}
                   --seed ${seed} --submaps ${submaps} --quiet --out ${glossy_mission_dir}/${name}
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

# The paper's comparison in the tank, seed 1, 25 submaps.
glossy_add_mission(tank_ours_1 ${tank} ours 1 25)
glossy_add_mission(tank_dead_reckoning_1 ${tank} dead_reckoning 1 25)
glossy_add_mission_check(ours_beats_dead_reckoning compare
  MISSIONS tank_ours_1 tank_dead_reckoning_1 VARS MIN_LOOPS=5)
glossy_add_mission_check(per_scan_time_flat scaling MISSIONS tank_ours_1)

# Loop closures are right: 5 seeds of ours and random_revisit.
set(correct_missions "")
foreach(seed 1 2 3 4 5)
  if(NOT seed EQUAL 1)
    glossy_add_mission(tank_ours_${seed} ${tank} ours ${seed} 25)
  endif()
  glossy_add_mission(tank_random_revisit_${seed} ${tank} random_revisit ${seed} 25)
  list(APPEND correct_missions tank_ours_${seed} tank_random_revisit_${seed})
endforeach()
glossy_add_mission_check(loop_closures_correct correct MISSIONS ${correct_missions})

# Reproducible: the same (configuration, world, seed) twice.
glossy_add_mission(tank_ours_7_a ${tank} ours 7 8)
glossy_add_mission(tank_ours_7_b ${tank} ours 7 8)
glossy_add_mission_check(reproducible identical MISSIONS tank_ours_7_a tank_ours_7_b)

# Every method completes in the tank and the harbour without a collision.
glossy_add_mission(tank_no_revisit_1 ${tank} no_revisit 1 25)
set(safe_missions tank_ours_1 tank_dead_reckoning_1 tank_no_revisit_1 tank_random_revisit_1)
foreach(method ours no_revisit random_revisit dead_reckoning)
  glossy_add_mission(harbour_${method}_1 ${harbour} ${method} 1 15)
  list(APPEND safe_missions harbour_${method}_1)
endforeach()
glossy_add_mission_check(no_collisions safe MISSIONS ${safe_missions} VARS MIN_SUBMAPS=10)
