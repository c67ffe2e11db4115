// SPDX-License-Identifier: MIT
#pragma once

#include "config/config.hpp"
#include "dds_hal/dds_hal.hpp"
#include "mapping/global_map.hpp"
#include "planning/nbv.hpp"

namespace glossy::app {

/// The global map's volume, resolution and initial free space (map.*, Table III) around
/// `start` (the vehicle's start position, world frame).
mapping::GlobalMapOptions MapOptionsFromConfig(const config::Config& c, const Eigen::Vector3d& start);

/// One submap map's storage: a scan and a vehicle box for each of capacities.scans_per_submap
/// scans, capacities.beams_per_scan ranges each.
mapping::SubmapMapCapacity SubmapMapCapacityFromConfig(const config::Config& c);

/// The next-best-view planner's settings (planner.*, hal.sonar.*, capacities.rrt_max_nodes).
planning::NbvOptions NbvOptionsFromConfig(const config::Config& c);

/// The DDS link's settings: hal.dds_config_file and domain, history depth (queues.sonar_depth),
/// the nominal sensor periods, validation and the sonar fan.
dds_hal::DdsOptions DdsOptionsFromConfig(const config::Config& c);

}  // namespace glossy::app
