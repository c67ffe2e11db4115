// SPDX-License-Identifier: MIT
#include "planning/from_config.hpp"

#include <algorithm>

#include "hal/from_config.hpp"

namespace glossy::planning {

NbvOptions NbvOptionsFromConfig(const config::Config& c) {
  NbvOptions o;
  o.extension_m = c.planner.rrt_extension_m;
  o.iterations = static_cast<int>(c.planner.nbv_iterations);
  o.max_iterations = static_cast<int>(c.planner.nbv_max_iterations);
  o.lambda = c.planner.nbv_lambda;
  o.min_gain = c.planner.nbv_min_gain;
  o.speed_mps = c.planner.virtual_velocity_mps;
  o.scan_period_s = 1.0 / c.hal.sonar.rate_hz;
  o.beam_stride = static_cast<int>(c.planner.gain_beam_stride);
  o.fan = hal::SonarFanFromConfig(c);
  o.max_nodes = static_cast<std::size_t>(c.capacities.rrt_max_nodes);
  o.seed = c.hal.seed;
  // The vehicle's centre stays depth_margin_m + half the box's height inside both the allowed
  // depths and the map volume (z down: the surface side is the minimum).
  const double clearance = c.planner.depth_margin_m + 0.5 * c.planner.vehicle_box_m[2];
  o.min_z_m = std::max(c.planner.min_depth_m, c.map.volume_min_m[2]) + clearance;
  o.max_z_m = std::min(c.planner.max_depth_m, c.map.volume_max_m[2]) - clearance;
  return o;
}

}  // namespace glossy::planning
