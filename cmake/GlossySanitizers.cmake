# SPDX-License-Identifier: MIT
# GLOSSY_SANITIZE: OFF, ON (ASan + UBSan on every target; UB reports abort, ASan's leak checker
# is on by default on Linux) or "thread" (ThreadSanitizer, for the concurrency tests).
if(GLOSSY_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(GLOSSY_SANITIZE)
  set(_glossy_san -fsanitize=address,undefined -fno-sanitize-recover=undefined
      -fno-omit-frame-pointer)
  add_compile_options(${_glossy_san})
  add_link_options(${_glossy_san})
endif()
