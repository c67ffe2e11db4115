# SPDX-License-Identifier: MIT
# saliency: GloSSy with an inverted index (vocabulary and word assignment to come, issue 5).
add_library(glossy_saliency STATIC src/glossy.cpp src/vocabulary.cpp)
target_include_directories(glossy_saliency PUBLIC include)
target_link_libraries(glossy_saliency PUBLIC glossy_alloc PRIVATE glossy_io)
glossy_target_warnings(glossy_saliency)
