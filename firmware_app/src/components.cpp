// SPDX-License-Identifier: MIT
#include "app/components.hpp"

#include "sim/sim_hal.hpp"

namespace glossy::app {
namespace {
Eigen::Vector3d V(const config::Vec3& v) { return {v[0], v[1], v[2]}; }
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

mapping::SubmapMapCapacity SubmapMapCapacityFromConfig(const config::Config& c) {
  return {2 * c.capacities.scans_per_submap, c.capacities.scans_per_submap * c.capacities.beams_per_scan};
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
  o.fan = sim::SonarFanFromConfig(c);
  o.max_nodes = static_cast<std::size_t>(c.capacities.rrt_max_nodes);
  o.seed = c.hal.seed;
  return o;
}

dds_hal::DdsOptions DdsOptionsFromConfig(const config::Config& c) {
  const sim::SimOptions s = sim::SimOptionsFromConfig(c);  // the nominal sensor periods
  dds_hal::DdsOptions d;
  d.config_file = c.hal.dds_config_file;
  d.domain_id = static_cast<std::uint32_t>(c.hal.dds_domain_id);
  d.history_depth = static_cast<std::uint32_t>(c.queues.sonar_depth);
  d.attitude_period_us = s.attitude_period_us;
  d.depth_period_us = s.depth_period_us;
  d.sonar_period_us = s.sonar_period_us;
  d.validation = s.validation;
  d.fan = s.fan;
  return d;
}

}  // namespace glossy::app
