// SPDX-License-Identifier: MIT
// Not part of mapping's interface (global_map.hpp is): what GlobalMap keeps of OctoMap for its
// key arithmetic and ray traversal, and the model of the heap its OctoMap mirror takes. Included
// by global_map.cpp, octomap_mirror.cpp and the tests that check the model against glibc.
#pragma once

#include <octomap/OcTree.h>

#include <cstddef>

namespace glossy::mapping::internal {

/// OctoMap's KeyRay capacity (keys), private in OctoMap 1.9 (checked by a test).
inline constexpr std::size_t kOctomapKeyRayKeys = 100000;

/// OctoMap's key arithmetic and ray traversal: an empty tree at the grid's resolution and one
/// key ray, both allocated once when the GlobalMap is constructed.
struct OctomapSpace {
  octomap::OcTree key_space{0.15};
  octomap::KeyRay ray;
};

/// Bytes glibc's malloc (64-bit) takes for a request of `n`: a chunk of n plus its 8-byte
/// header, rounded up to 16, at least 32; requests from the mmap threshold take whole pages.
[[nodiscard]] std::size_t MallocBytes(std::size_t n) noexcept;

/// An OcTree's own heap while empty: its key-ray buffer, the vector holding it, and 4 KiB for
/// the small rest (the level-size table).
[[nodiscard]] std::size_t TreeFixedBytes() noexcept;

/// Heap of an OcTree with `nodes` nodes of which `leaves` are leaves: the nodes, the inner
/// nodes' arrays of eight child pointers, the tree object and its key-ray buffer, each
/// allocation as glibc's malloc stores it (OctoMap's memoryUsage() counts the nodes and arrays
/// without the allocator's share). Saturates at alloc::kSizeOverflow.
[[nodiscard]] std::size_t OctreeHeapBytes(std::size_t nodes, std::size_t leaves) noexcept;

}  // namespace glossy::mapping::internal
