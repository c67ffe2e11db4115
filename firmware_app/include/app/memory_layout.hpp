// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>

#include "alloc/memory_plan.hpp"
#include "alloc/status.hpp"
#include "config/config.hpp"

namespace glossy::app {

/// Adds glossyd's sub-arenas to `plan`, each sized from the configuration's capacities (the
/// report's "sized by" column says how). Components that exist size themselves through their
/// own RequiredBytes; the others use the per-item sizes documented in memory_layout.cpp.
/// Arena bytes of an SpscQueue of `depth` items of `item_bytes` (alignment ≤ 8) each.
[[nodiscard]] std::size_t QueueBytes(std::uint64_t depth, std::size_t item_bytes);

[[nodiscard]] Status PlanMemory(const config::Config& config, alloc::MemoryPlan& plan);

}  // namespace glossy::app
