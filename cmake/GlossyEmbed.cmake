# SPDX-License-Identifier: MIT
# glossy_embed_file(target SYMBOL FILE): compiles FILE's bytes into `target` as
#   extern "C" const unsigned char SYMBOL[]; extern "C" const unsigned long SYMBOL_size;
# The generated source is rebuilt when FILE changes.
set(GLOSSY_EMBED_SCRIPT "${CMAKE_CURRENT_LIST_DIR}/embed_file.cmake")

function(glossy_embed_file target symbol file)
  get_filename_component(abs "${file}" ABSOLUTE)
  set(out "${CMAKE_CURRENT_BINARY_DIR}/embedded/${symbol}.c")
  add_custom_command(
    OUTPUT "${out}"
    COMMAND ${CMAKE_COMMAND} -DINPUT=${abs} -DOUTPUT=${out} -DSYMBOL=${symbol}
            -P "${GLOSSY_EMBED_SCRIPT}"
    DEPENDS "${abs}" "${GLOSSY_EMBED_SCRIPT}"
    COMMENT "Embedding ${file} as ${symbol}"
    VERBATIM)
  target_sources(${target} PRIVATE "${out}")
endfunction()
