// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdint>

#include "alloc/memory_plan.hpp"
#include "alloc/status.hpp"
#include "config/config.hpp"

namespace glossy::firmware_app {

/// Adds glossyd's sub-arenas to `plan`, each sized from the configuration's capacities (the
/// report's "sized by" column says how): every component by its own RequiredBytes, the submap
/// store (whose owner, the mission pipeline, is not built yet) by per-item sizes.
[[nodiscard]] Status PlanMemory(const config::Config& config, alloc::MemoryPlan& plan);

}  // namespace glossy::firmware_app
