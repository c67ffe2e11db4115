// SPDX-License-Identifier: MIT
#pragma once

#include "config/config.hpp"
#include "planning/nbv.hpp"

namespace glossy::planning {

/// The next-best-view planner's settings: planner.*, the sonar's fan and scan rate (hal.sonar.*),
/// capacities.rrt_max_nodes and the seed.
[[nodiscard]] NbvOptions NbvOptionsFromConfig(const config::Config& c);

}  // namespace glossy::planning
