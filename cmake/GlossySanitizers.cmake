# SPDX-License-Identifier: MIT
# GLOSSY_SANITIZE: ASan + UBSan on every target of the build. UB reports abort (no recovery);
# ASan's leak checker is on by default on Linux.
if(GLOSSY_SANITIZE)
  set(_glossy_san -fsanitize=address,undefined -fno-sanitize-recover=undefined
      -fno-omit-frame-pointer)
  add_compile_options(${_glossy_san})
  add_link_options(${_glossy_san})
endif()
