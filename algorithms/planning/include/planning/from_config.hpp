// SPDX-License-Identifier: MIT
#pragma once

#include "config/config.hpp"
#include "planning/nbv.hpp"

namespace glossy::planning {

/// The next-best-view planner's settings: planner.*, the sonar's fan and scan rate (hal.sonar.*),
/// capacities.rrt_max_nodes and the seed. The depth limits are planner.min_depth_m …
/// max_depth_m intersected with the map volume's z range, each moved inwards by
/// planner.depth_margin_m + half of planner.vehicle_box_m's height; ClampDepth narrows them to a
/// world's water column.
[[nodiscard]] NbvOptions NbvOptionsFromConfig(const config::Config& c);

}  // namespace glossy::planning
