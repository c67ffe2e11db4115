# SPDX-License-Identifier: MIT
# Script mode: runs CMD (a ;-list), requires exit code EXIT (default 0) and, when given, that the
# combined stdout+stderr matches REGEX. A crash or any other exit code fails the test. When a
# file of REQUIRES (a |-list) is absent, prints "SKIPPED: reference data ..." (the test's
# SKIP_REGULAR_EXPRESSION) with the reason and runs nothing.
if(DEFINED REQUIRES)
  string(REPLACE "|" ";" requires "${REQUIRES}")
  foreach(file IN LISTS requires)
    if(NOT EXISTS "${file}")
      message(STATUS "SKIPPED: reference data ${file} is absent (../shared/data not present)")
      return()
    endif()
  endforeach()
endif()
string(REPLACE "|" ";" cmd "${CMD}")
execute_process(COMMAND ${cmd} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT DEFINED EXIT)
  set(EXIT 0)
endif()
set(all "${out}${err}")
if(NOT "${rc}" STREQUAL "${EXIT}")
  message(FATAL_ERROR "expected exit code ${EXIT}, got '${rc}'\n--- output ---\n${all}")
endif()
if(DEFINED REGEX AND NOT all MATCHES "${REGEX}")
  message(FATAL_ERROR "output does not match '${REGEX}'\n--- output ---\n${all}")
endif()
message(STATUS "exit ${rc} as expected")
