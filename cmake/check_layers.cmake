# SPDX-License-Identifier: MIT
# Checks that no library includes a header of a layer above it (docs/ARCHITECTURE.md §2).
# Run as: cmake -DSOURCE_DIR=<repo> -P cmake/check_layers.cmake (CTest runs it as layers.check).
# Each rule: "folder|prefix,prefix": the include prefixes ("alloc" for "alloc/...") its sources may use;
# a folder's own prefix is always allowed. A prefix not listed for a folder is a violation.
cmake_minimum_required(VERSION 3.25)
if(NOT SOURCE_DIR)
  set(SOURCE_DIR "${CMAKE_CURRENT_LIST_DIR}/..")
endif()

set(rules
  "alloc|"
  "io|alloc"
  "status|alloc"
  "config|alloc,io"
  "algorithms/geometry|alloc"
  "hal/include|alloc,geometry,config"
  "hal/src|alloc,geometry,config"
  "hal/sim|alloc,geometry,hal,config,io"
  "hal/replay|alloc,geometry,hal,io"
  "hal/dds|alloc,geometry,hal,io,config"
  "algorithms/nav|alloc,geometry,hal"
  "algorithms/submap|alloc,geometry,hal"
  "algorithms/features|alloc,geometry,io"
  "algorithms/saliency|alloc,io,features"
  "algorithms/registration|alloc,geometry,features"
  "algorithms/slam|alloc,geometry,io"
  "algorithms/mapping|alloc,geometry,hal,config"
  "algorithms/planning|alloc,geometry,hal,mapping,slam,config"
  "algorithms/policy|alloc,geometry,hal,config,mapping,planning,saliency,slam"
  "web|alloc,status,config"
  "algorithms/mission|alloc,geometry,hal,config,io,status,nav,submap,features,saliency,registration,slam,mapping,planning,policy"
)

# The include prefix of each folder's public headers: its path ("hal/sim" for "hal/sim/..."),
# except hal's own headers ("hal/..."), which hal/include and hal/src share.
set(own_prefix_hal/include hal)
set(own_prefix_hal/src hal)

set(violations 0)
foreach(rule IN LISTS rules)
  string(REPLACE "|" ";" parts "${rule}")
  string(REPLACE "," ";" parts "${parts}")
  list(GET parts 0 folder)
  list(LENGTH parts n)
  set(allowed "")
  if(n GREATER 1)
    list(SUBLIST parts 1 -1 allowed)
  endif()
  if(DEFINED own_prefix_${folder})
    list(APPEND allowed ${own_prefix_${folder}})
  elseif(folder MATCHES "^hal/")
    list(APPEND allowed ${folder})
  else()
    get_filename_component(own "${folder}" NAME)
    list(APPEND allowed ${own})
  endif()
  file(GLOB_RECURSE sources "${SOURCE_DIR}/${folder}/*.hpp" "${SOURCE_DIR}/${folder}/*.cpp"
       "${SOURCE_DIR}/${folder}/*.h")
  if(NOT sources)
    message(SEND_ERROR "layers: no sources under ${folder} (rule out of date?)")
    math(EXPR violations "${violations} + 1")
  endif()
  foreach(source IN LISTS sources)
    file(STRINGS "${source}" includes REGEX "^[ \t]*#[ \t]*include[ \t]*\"[^\"]+\"")
    foreach(line IN LISTS includes)
      string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*\"([^\"]+)\".*" "\\1" header "${line}")
      if(NOT header MATCHES "/")
        continue()  # a header of the same folder, or a generated one (hauv.h)
      endif()
      # The library a header belongs to: hal/sim, hal/replay and hal/dds by their two-part
      # prefix, every other library by its first path component.
      if(header MATCHES "^hal/(sim|replay|dds)/")
        string(REGEX REPLACE "^(hal/[a-z]+)/.*" "\\1" prefix "${header}")
      else()
        string(REGEX REPLACE "/.*" "" prefix "${header}")
      endif()
      if(prefix STREQUAL "..")
        message(SEND_ERROR "layers: ${source} includes \"${header}\" by a relative path")
        math(EXPR violations "${violations} + 1")
        continue()
      endif()
      list(FIND allowed "${prefix}" found)
      if(found EQUAL -1)
        file(RELATIVE_PATH rel "${SOURCE_DIR}" "${source}")
        message(SEND_ERROR "layers: ${rel} includes \"${header}\": ${folder} may use only "
                           "${allowed}")
        math(EXPR violations "${violations} + 1")
      endif()
    endforeach()
  endforeach()
endforeach()

if(violations GREATER 0)
  message(FATAL_ERROR "layers: ${violations} include(s) against the dependency direction")
endif()
message(STATUS "layers: every library includes only the layers below it")
