# SPDX-License-Identifier: MIT
# glossy eval (issue 15) as an operator runs it: a small evaluation end to end (2 methods x 2
# seeds of 3-submap missions in the tank), its reproducibility, --compare, failed runs and bad
# input. Included from tests/CMakeLists.txt; run as a script (cmake -DEVAL_DIR=DIR -DEVAL_ROWS=N
# -P this file) it checks an evaluation's outputs instead, and with -DEVAL_FAILED=... the outputs
# of one with failed runs.
if(CMAKE_SCRIPT_MODE_FILE AND DEFINED EVAL_FAILED)
  # EVAL_FAILED: the failed runs, "world,method,seed ..." (a `failed` row of results.csv with
  # every other column empty); EVAL_FAILED_LINE: the "Failed runs" line table.md must have;
  # EVAL_PNGS: whether the PNGs must exist (when gnuplot is on PATH) or must not.
  foreach(f results.csv table.md summary.json)
    if(NOT EXISTS "${EVAL_DIR}/${f}")
      message(FATAL_ERROR "${EVAL_DIR}/${f} is missing")
    endif()
  endforeach()
  file(READ "${EVAL_DIR}/results.csv" csv)
  string(REPEAT "," 14 empty)  # end and the 13 metrics
  string(REPLACE " " ";" failed "${EVAL_FAILED}")
  foreach(run IN LISTS failed)
    string(FIND "${csv}" "\n${run},failed${empty}\n" at)
    if(at LESS 0)
      message(FATAL_ERROR "${EVAL_DIR}/results.csv lacks the row '${run},failed${empty}':\n${csv}")
    endif()
  endforeach()
  file(READ "${EVAL_DIR}/table.md" table)
  string(FIND "${table}" "\n${EVAL_FAILED_LINE}\n" at)
  if(at LESS 0)
    message(FATAL_ERROR "${EVAL_DIR}/table.md lacks '${EVAL_FAILED_LINE}':\n${table}")
  endif()
  find_program(gnuplot gnuplot)
  foreach(png fig7_u_r.png fig10_closures_observed.png fig9_error_topview.png)
    set(p "${EVAL_DIR}/plots/${png}")
    if(EVAL_PNGS AND gnuplot AND NOT EXISTS "${p}")
      message(FATAL_ERROR "${p} is missing (gnuplot is ${gnuplot})")
    elseif(NOT EVAL_PNGS AND EXISTS "${p}")
      message(FATAL_ERROR "${p} exists, but no run succeeded")
    endif()
  endforeach()
  list(LENGTH failed n)
  message(STATUS "failed runs ok: ${n}")
  return()
endif()
if(CMAKE_SCRIPT_MODE_FILE)
  foreach(f results.csv table.md summary.json)
    if(NOT EXISTS "${EVAL_DIR}/${f}")
      message(FATAL_ERROR "${EVAL_DIR}/${f} is missing")
    endif()
  endforeach()
  file(STRINGS "${EVAL_DIR}/results.csv" lines)
  list(LENGTH lines n)
  math(EXPR rows "${n} - 1")
  if(NOT rows EQUAL EVAL_ROWS)
    message(FATAL_ERROR "${EVAL_DIR}/results.csv has ${rows} rows, expected ${EVAL_ROWS}")
  endif()
  list(SUBLIST lines 1 -1 body)
  foreach(line IN LISTS body)
    if(NOT line MATCHES "^tank,(ours|dead_reckoning),[12],ok,")
      message(FATAL_ERROR "${EVAL_DIR}/results.csv: unexpected row '${line}'")
    endif()
  endforeach()
  file(READ "${EVAL_DIR}/table.md" table)
  foreach(want "## tank" "| ours | 2/2 |" "| dead_reckoning | 2/2 |" "| ours − | n |"
          "| dead_reckoning | 2 | ")
    string(FIND "${table}" "${want}" at)
    if(at LESS 0)
      message(FATAL_ERROR "${EVAL_DIR}/table.md lacks '${want}':\n${table}")
    endif()
  endforeach()
  find_program(gnuplot gnuplot)
  if(gnuplot)
    foreach(png fig7_u_r.png fig10_closures_observed.png fig9_error_topview.png)
      set(p "${EVAL_DIR}/plots/${png}")
      if(NOT EXISTS "${p}")
        message(FATAL_ERROR "${p} is missing (gnuplot is ${gnuplot})")
      endif()
      file(SIZE "${p}" size)
      if(size LESS 1000)
        message(FATAL_ERROR "${p} has only ${size} bytes")
      endif()
    endforeach()
  else()
    message(STATUS "gnuplot is not on PATH: the PNGs are not checked")
  endif()
  message(STATUS "eval outputs ok: ${rows} runs")
  return()
endif()

set(eval_small_args eval --world config/worlds/tank.json --methods ours,dead_reckoning --seeds 1-2
    --submaps 3 --jobs 2)
set(eval_a ${CMAKE_BINARY_DIR}/eval_small)
set(eval_b ${CMAKE_BINARY_DIR}/eval_small_again)
glossy_add_cli_test(glossy.eval_small functional
  COMMAND $<TARGET_FILE:glossy> ${eval_small_args} --out ${eval_a}
  REGEX "\\{\"runs\":4,\"ok\":4,\"failed\":0,\"failed_runs\":\\[\\].*\\[4/4\\] tank [a-z_]+ [12]: ok in ")
glossy_add_cli_test(glossy.eval_small_again functional
  COMMAND $<TARGET_FILE:glossy> ${eval_small_args} --out ${eval_b}
  REGEX "\\{\"runs\":4,\"ok\":4,\"failed\":0,")
set_tests_properties(glossy.eval_small PROPERTIES FIXTURES_SETUP eval_small TIMEOUT 300)
set_tests_properties(glossy.eval_small_again PROPERTIES FIXTURES_SETUP eval_small_again TIMEOUT 300)
glossy_add_cli_test(glossy.eval_small_outputs functional
  COMMAND ${CMAKE_COMMAND} -DEVAL_DIR=${eval_a} -DEVAL_ROWS=4 -P ${CMAKE_CURRENT_SOURCE_DIR}/eval_cli.cmake
  REGEX "eval outputs ok: 4 runs")
set_tests_properties(glossy.eval_small_outputs PROPERTIES FIXTURES_REQUIRED eval_small)
# The same evaluation twice: byte-identical results.csv and table.md.
glossy_add_cli_test(glossy.eval_results_reproducible functional
  COMMAND ${CMAKE_COMMAND} -E compare_files ${eval_a}/results.csv ${eval_b}/results.csv)
glossy_add_cli_test(glossy.eval_table_reproducible functional
  COMMAND ${CMAKE_COMMAND} -E compare_files ${eval_a}/table.md ${eval_b}/table.md)
glossy_add_cli_test(glossy.eval_compare functional
  COMMAND $<TARGET_FILE:glossy> eval --compare ${eval_a} ${eval_b}
  REGEX "\"only_in_a\":\\[\\],\"only_in_b\":\\[\\].*c2c_mean_m +[0-9.e-]+ +[0-9.e-]+ +\\+0 +\\+0\\.0 %")
set_tests_properties(glossy.eval_results_reproducible glossy.eval_table_reproducible
  glossy.eval_compare PROPERTIES FIXTURES_REQUIRED "eval_small;eval_small_again")

# Failed runs (glossyd exits 1 with an empty log): exit 1, `failed` rows, listed under the
# table, no plot (gnuplot would refuse a world without a point) and no abort on the empty log.
set(eval_failing ${CMAKE_CURRENT_BINARY_DIR}/eval_failing)
glossy_add_cli_test(glossy.eval_glossyd_fails functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> eval --world config/worlds/tank.json --methods ours --seeds 1-2
          --glossyd /bin/false --out ${eval_failing}
  REGEX "\\{\"runs\":2,\"ok\":0,\"failed\":2,\"failed_runs\":\\[\"tank-ours-1\",\"tank-ours-2\"\\].*\"plots\":\"skipped: no run succeeded\".*\\[2/2\\] tank ours [12]: FAILED in [0-9.]+ s: glossyd exited with code 1 — done\n  [^\n]*/runs/tank-ours-[12]/log is empty\n")
set_tests_properties(glossy.eval_glossyd_fails PROPERTIES FIXTURES_SETUP eval_failing)
glossy_add_cli_test(glossy.eval_glossyd_fails_outputs functional
  COMMAND ${CMAKE_COMMAND} -DEVAL_DIR=${eval_failing} "-DEVAL_FAILED=tank,ours,1 tank,ours,2"
          "-DEVAL_FAILED_LINE=Failed runs (in no mean): tank-ours-1 tank-ours-2" -DEVAL_PNGS=OFF
          -P ${CMAKE_CURRENT_SOURCE_DIR}/eval_cli.cmake
  REGEX "failed runs ok: 2")
set_tests_properties(glossy.eval_glossyd_fails_outputs PROPERTIES FIXTURES_REQUIRED eval_failing)
# Every run of one world fails (a glossyd that refuses the harbour): the other world is plotted.
set(eval_fake_glossyd ${CMAKE_CURRENT_BINARY_DIR}/eval_fake_glossyd.sh)
file(GENERATE OUTPUT ${eval_fake_glossyd} CONTENT [=[#!/bin/sh
# glossyd, except that every harbour run fails (glossy.eval_world_fails).
case "$*" in
  *harbour*) echo "fake glossyd: no harbour" >&2; exit 3 ;;
esac
exec "$<TARGET_FILE:glossyd>" "$@"
]=] FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ
     WORLD_EXECUTE)
set(eval_world_fails ${CMAKE_CURRENT_BINARY_DIR}/eval_world_fails)
glossy_add_cli_test(glossy.eval_world_fails functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> eval --world config/worlds/tank.json,config/worlds/harbour.json
          --methods ours --seeds 1 --submaps 2 --glossyd ${eval_fake_glossyd} --out ${eval_world_fails}
  REGEX "\"ok\":1,\"failed\":1,\"failed_runs\":\\[\"harbour-ours-1\"\\].*\"plots\":\"(written|skipped: gnuplot is not on PATH)\".*harbour ours 1: FAILED in [0-9.]+ s: glossyd exited with code 3.*  \\| fake glossyd: no harbour\n.*no run of harbour succeeded: it is in no plot")
set_tests_properties(glossy.eval_world_fails PROPERTIES FIXTURES_SETUP eval_world_fails)
glossy_add_cli_test(glossy.eval_world_fails_outputs functional
  COMMAND ${CMAKE_COMMAND} -DEVAL_DIR=${eval_world_fails} -DEVAL_FAILED=harbour,ours,1
          "-DEVAL_FAILED_LINE=Failed runs (in no mean): harbour-ours-1" -DEVAL_PNGS=ON
          -P ${CMAKE_CURRENT_SOURCE_DIR}/eval_cli.cmake
  REGEX "failed runs ok: 1")
set_tests_properties(glossy.eval_world_fails_outputs PROPERTIES FIXTURES_REQUIRED eval_world_fails)

# Bad input: a located error, exit 2 for the command line, 1 for files.
glossy_add_cli_test(glossy.eval_bad_method functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> eval --world config/worlds/tank.json --methods ours,best --seeds 1
          --out ${CMAKE_CURRENT_BINARY_DIR}/eval_bad
  REGEX "glossy eval: --methods: unknown method 'best' \\(ours, no_revisit, random_revisit or dead_reckoning\\)\nusage: glossy eval")
glossy_add_cli_test(glossy.eval_bad_seeds functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> eval --world config/worlds/tank.json --methods ours --seeds 5-1
          --out ${CMAKE_CURRENT_BINARY_DIR}/eval_bad
  REGEX "--seeds: the range '5-1' runs backwards")
glossy_add_cli_test(glossy.eval_seed_not_integer functional EXIT 2
  COMMAND $<TARGET_FILE:glossy> eval --world config/worlds/tank.json --methods ours --seeds 1,2.5
          --out ${CMAKE_CURRENT_BINARY_DIR}/eval_bad
  REGEX "--seeds needs a seed \\(non-negative integer\\) in \\[0, 9223372036854775807\\], not '2.5'")
glossy_add_cli_test(glossy.eval_missing_world functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> eval --world config/worlds/tank.json,/nonexistent/w.json
          --methods ours --seeds 1 --out ${CMAKE_CURRENT_BINARY_DIR}/eval_bad
  REGEX "glossy eval: --world /nonexistent/w.json: no such file")
set(eval_bad_csv ${CMAKE_CURRENT_BINARY_DIR}/eval_bad_csv)
file(WRITE ${eval_bad_csv}/results.csv "world,method,seed\ntank,ours,1\n")
glossy_add_cli_test(glossy.eval_out_not_creatable functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> eval --world config/worlds/tank.json --methods ours --seeds 1
          --out ${eval_bad_csv}/results.csv/out
  REGEX "glossy eval: --out [^\n]*results.csv/out: cannot create [^\n]*results.csv/out/runs: Not a directory")
glossy_add_cli_test(glossy.eval_compare_bad_csv functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> eval --compare ${eval_bad_csv} ${eval_bad_csv}
  REGEX "eval_bad_csv/results.csv:1: not a glossy eval results.csv \\(the header is 'world,method,seed'\\)")
glossy_add_cli_test(glossy.eval_compare_missing functional EXIT 1
  COMMAND $<TARGET_FILE:glossy> eval --compare /nonexistent ${eval_bad_csv}
  REGEX "/nonexistent/results.csv: cannot open")
