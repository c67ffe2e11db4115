// SPDX-License-Identifier: MIT
#include "mapping/internal/octomap_mirror.hpp"

#include <unistd.h>

#include <algorithm>

#include "alloc/checked_size.hpp"

namespace glossy::mapping::internal {

std::size_t MallocBytes(std::size_t n) noexcept {
  static const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  if (n >= 128 * 1024) return (n + 16 + page - 1) / page * page;
  return std::max<std::size_t>(32, (n + 8 + 15) / 16 * 16);
}

std::size_t TreeFixedBytes() noexcept {
  return MallocBytes(kOctomapKeyRayKeys * sizeof(octomap::OcTreeKey)) +
         MallocBytes(sizeof(octomap::KeyRay)) + 4096;
}

std::size_t OctreeHeapBytes(std::size_t nodes, std::size_t leaves) noexcept {
  const alloc::CheckedSize n = nodes;
  return (alloc::CheckedSize(MallocBytes(sizeof(octomap::OcTree) + 32)) + TreeFixedBytes() +
          n * MallocBytes(sizeof(octomap::OcTreeNode)) +
          (n - leaves) * MallocBytes(8 * sizeof(octomap::AbstractOcTreeNode*)))
      .value();
}

}  // namespace glossy::mapping::internal
