// SPDX-License-Identifier: MIT
#include "mission/from_config.hpp"

#include <cmath>
#include <numbers>

namespace glossy::mission {

features::DescribeOptions DescribeOptionsFromConfig(const config::Config& c) {
  features::DescribeOptions o;
  o.normal_radius_m = static_cast<float>(c.features.normal_radius_m);
  o.harris.radius = static_cast<float>(c.features.harris_radius_m);
  o.harris.threshold = static_cast<float>(c.features.harris_threshold);
  o.shot_radius_m = static_cast<float>(c.features.shot_radius_m);
  return o;
}

nav::FaultOptions DeadReckoningFaultsFromConfig(const config::Config& c) noexcept {
  return {std::llround(1e6 / c.hal.dvl_rate_hz),
          c.slam.attitude_spike_deg * std::numbers::pi / 180.0,
          static_cast<std::uint32_t>(c.slam.frozen_depth_readings)};
}

submap::Anchor SubmapAnchorFromConfig(const config::Config& c) noexcept {
  return c.slam.submap_anchor == config::SubmapAnchor::kFirst ? submap::Anchor::kFirst
                                                              : submap::Anchor::kMiddle;
}

}  // namespace glossy::mission
