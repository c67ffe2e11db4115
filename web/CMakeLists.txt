# SPDX-License-Identifier: MIT
# web: the read-only status server (Civetweb) and the operator page, embedded in the binary.
# It reads what the mission publishes (status/) and knows nothing of the algorithms.
set(GLOSSY_CHART_JS "/usr/share/javascript/chart.js/chart.min.js" CACHE FILEPATH
    "Chart.js 3 (UMD build) embedded into the operator page (Debian's libjs-chart.js)")
if(NOT EXISTS "${GLOSSY_CHART_JS}")
  message(FATAL_ERROR "web: ${GLOSSY_CHART_JS} is missing (install libjs-chart.js: scripts/setup.sh)")
endif()

add_library(glossy_web STATIC src/render.cpp src/status_server.cpp)
target_include_directories(glossy_web PUBLIC include)
target_link_libraries(glossy_web PUBLIC glossy_alloc glossy_status glossy_config
                      PRIVATE civetweb::civetweb)
glossy_embed_file(glossy_web glossy_web_index_html assets/index.html)
glossy_embed_file(glossy_web glossy_web_app_js assets/app.js)
glossy_embed_file(glossy_web glossy_web_style_css assets/style.css)
glossy_embed_file(glossy_web glossy_web_favicon_svg assets/favicon.svg)
glossy_embed_file(glossy_web glossy_web_chart_js "${GLOSSY_CHART_JS}")
glossy_embed_file(glossy_web glossy_web_schema_json ${PROJECT_SOURCE_DIR}/docs/status-api.schema.json)
glossy_target_warnings(glossy_web)
