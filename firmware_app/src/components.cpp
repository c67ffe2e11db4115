// SPDX-License-Identifier: MIT
#include "app/components.hpp"

#include <numbers>

namespace glossy::app {
namespace {
Eigen::Vector3d V(const config::Vec3& v) { return {v[0], v[1], v[2]}; }
constexpr double kDeg = std::numbers::pi / 180.0;
}  // namespace

mapping::GlobalMapOptions MapOptionsFromConfig(const config::Config& c, const Eigen::Vector3d& start) {
  mapping::GlobalMapOptions o;
  o.volume_min_m = V(c.map.volume_min_m);
  o.volume_max_m = V(c.map.volume_max_m);
  o.resolution_m = c.map.voxel_resolution_m;
  o.initial_free_center_m = start;
  o.initial_free_size_m = V(c.map.initial_free_space_m);
  o.max_submaps = static_cast<std::uint32_t>(c.capacities.max_submaps);
  return o;
}

planning::NbvOptions NbvOptionsFromConfig(const config::Config& c) {
  planning::NbvOptions o;
  o.extension_m = c.planner.rrt_extension_m;
  o.iterations = static_cast<int>(c.planner.nbv_iterations);
  o.max_iterations = static_cast<int>(c.planner.nbv_max_iterations);
  o.lambda = c.planner.nbv_lambda;
  o.min_gain = c.planner.nbv_min_gain;
  o.speed_mps = c.planner.virtual_velocity_mps;
  o.scan_period_s = 1.0 / c.hal.sim.sonar_rate_hz;
  o.beam_stride = static_cast<int>(c.planner.gain_beam_stride);
  o.fan.beam_count = static_cast<std::uint16_t>(c.capacities.beams_per_scan);
  o.fan.fov_rad = c.hal.sonar.fov_deg * kDeg;
  o.fan.beam_width_rad = c.hal.sonar.beam_width_deg * kDeg;
  o.fan.min_range_m = c.hal.sonar.min_range_m;
  o.fan.max_range_m = c.hal.sonar.max_range_m;
  o.fan.mount = {c.hal.sonar.mount_position_m[0], c.hal.sonar.mount_position_m[1],
                 c.hal.sonar.mount_position_m[2], c.hal.sonar.mount_rpy_deg[0] * kDeg,
                 c.hal.sonar.mount_rpy_deg[1] * kDeg, c.hal.sonar.mount_rpy_deg[2] * kDeg};
  o.max_nodes = static_cast<std::size_t>(c.capacities.rrt_max_nodes);
  o.seed = c.hal.seed;
  return o;
}

}  // namespace glossy::app
