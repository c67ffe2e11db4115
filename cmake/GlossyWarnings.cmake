# SPDX-License-Identifier: MIT
# glossy_target_warnings(target): the house warning set; -Werror when GLOSSY_WERROR is on.
function(glossy_target_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wshadow -Wcast-align -Wconversion -Wdouble-promotion -Wformat=2
    -Wimplicit-fallthrough
    $<$<COMPILE_LANGUAGE:CXX>:-Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual>)
  if(GLOSSY_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
