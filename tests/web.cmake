# SPDX-License-Identifier: MIT
# The status server as an operator, a monitoring system and a browser meet it (issue 14):
# a paced glossyd mission on a free port of 127.0.0.1, checked from outside while it flies.
# Debian's python3 (with python3-jsonschema and python3-prometheus-client), node with
# puppeteer-core (tests/web/package-lock.json) and chromium come from scripts/setup.sh.
find_program(GLOSSY_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(GLOSSY_NODE node)
set(glossy_web_dir ${CMAKE_BINARY_DIR}/web-tests)

if(GLOSSY_PYTHON3)
  add_test(NAME web.status_api
           COMMAND ${GLOSSY_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/web/status_api_test.py
                   $<TARGET_FILE:glossyd> --schema ${PROJECT_SOURCE_DIR}/docs/status-api.schema.json
                   --out ${glossy_web_dir}/status_api
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(web.status_api PROPERTIES LABELS functional TIMEOUT 150)
  # 200 clients for 30 s while a mission flies: alone, so that what it measures is the server.
  add_test(NAME web.load
           COMMAND ${GLOSSY_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/web/load_test.py
                   $<TARGET_FILE:glossyd> --clients 200 --duration 30 --out ${glossy_web_dir}/load
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(web.load PROPERTIES LABELS system TIMEOUT 180 RUN_SERIAL TRUE)
  # Hostile clients (issue 16): slow readers, 200 idle connections, oversized and unterminated
  # headers, a burst of 1,000 short connections, one after the other while a mission flies.
  add_test(NAME web.hostile
           COMMAND ${GLOSSY_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/web/hostile_test.py
                   $<TARGET_FILE:glossyd> --out ${glossy_web_dir}/hostile
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(web.hostile PROPERTIES LABELS system TIMEOUT 180 RUN_SERIAL TRUE)
  # The status shows sensor faults while they happen (issue 16).
  add_test(NAME web.faults
           COMMAND ${GLOSSY_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/web/faults_status_test.py
                   $<TARGET_FILE:glossyd> --out ${glossy_web_dir}/faults
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(web.faults PROPERTIES LABELS system TIMEOUT 90 RUN_SERIAL TRUE)
else()
  message(WARNING "web tests: /usr/bin/python3 not found (scripts/setup.sh installs it)")
endif()

if(GLOSSY_NODE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/web/node_modules/puppeteer-core)
  add_test(NAME web.browser
           COMMAND ${GLOSSY_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web/browser_test.mjs
                   --glossyd $<TARGET_FILE:glossyd> --out ${glossy_web_dir}/browser
                   --cwd ${PROJECT_SOURCE_DIR} --min-candidates 1
                   # A tighter D(Σ_allow): U_r passes 1 within the 5 submaps, so the last
                   # decision has candidates and the table comparison checks real rows.
                   --config-args --set policy.allowed_d_opt=0.0003
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # End to end through a real browser (label system: not repeated under the sanitizers, where
  # web.status_api already drives the ASan glossyd with every kind of request).
  set_tests_properties(web.browser PROPERTIES LABELS system TIMEOUT 180)
else()
  # Registered anyway, so that a missing set-up fails loudly instead of vanishing.
  add_test(NAME web.browser COMMAND ${CMAKE_COMMAND} -E echo
           "web.browser: node or tests/web/node_modules missing: run scripts/setup.sh")
  set_tests_properties(web.browser PROPERTIES LABELS functional WILL_FAIL TRUE)
endif()
