// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>

namespace glossy::alloc {

/// What every bounded resource reports (arenas in bytes, pools and queues in items): its
/// capacity, current use, the highest use seen, and how many requests it had to refuse or drop.
struct ResourceStats {
  std::uint64_t capacity = 0;
  std::uint64_t used = 0;
  std::uint64_t high_water = 0;
  std::uint64_t overflows = 0;
};

}  // namespace glossy::alloc
