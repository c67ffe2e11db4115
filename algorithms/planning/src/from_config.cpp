// SPDX-License-Identifier: MIT
#include "planning/from_config.hpp"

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
  return o;
}

}  // namespace glossy::planning
