# SPDX-License-Identifier: MIT
include(GoogleTest)

# glossy_add_gtest(NAME name LABEL unit|functional|system SOURCES ... LIBS ...)
# One GoogleTest binary; each test case becomes a CTest test carrying LABEL.
function(glossy_add_gtest)
  cmake_parse_arguments(T "" "NAME;LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 120)
  endif()
  add_executable(${T_NAME} ${T_SOURCES})
  glossy_target_warnings(${T_NAME})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} glossy_test_support GTest::gtest
                        GTest::gmock glossy_alloc_hook)
  target_compile_definitions(${T_NAME} PRIVATE
    GLOSSY_SHARED_DATA_DIR="${GLOSSY_SHARED_DATA_DIR}"
    GLOSSY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${T_NAME}
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${T_LABEL}" TIMEOUT ${T_TIMEOUT}
               # GTEST_SKIP (absent reference data) shows as skipped in CTest, not as passed.
               SKIP_REGULAR_EXPRESSION "  SKIPPED ]")
endfunction()
