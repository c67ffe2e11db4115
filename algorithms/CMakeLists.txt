# SPDX-License-Identifier: MIT
add_subdirectory(geometry)
add_subdirectory(nav)
add_subdirectory(submap)
add_subdirectory(mapping)
add_subdirectory(slam)
add_subdirectory(features)
add_subdirectory(saliency)
add_subdirectory(registration)
