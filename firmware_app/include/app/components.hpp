// SPDX-License-Identifier: MIT
#pragma once

#include "config/config.hpp"
#include "mapping/global_map.hpp"
#include "planning/nbv.hpp"

namespace glossy::app {

/// The global map's volume, resolution and initial free space (map.*, Table III) around
/// `start` (the vehicle's start position, world frame).
mapping::GlobalMapOptions MapOptionsFromConfig(const config::Config& c, const Eigen::Vector3d& start);

/// The next-best-view planner's settings (planner.*, hal.sonar.*, capacities.rrt_max_nodes).
planning::NbvOptions NbvOptionsFromConfig(const config::Config& c);

}  // namespace glossy::app
