// SPDX-License-Identifier: MIT
#pragma once

#include "config/config.hpp"
#include "features/describe.hpp"
#include "nav/dead_reckoning.hpp"
#include "submap/submap_builder.hpp"

namespace glossy::mission {

/// The submap description settings from the configuration's "features" block: normal_radius_m,
/// harris_radius_m, harris_threshold and shot_radius_m (the other Harris3D settings keep PCL's
/// defaults: the HARRIS response, non-maximum suppression, refinement).
[[nodiscard]] features::DescribeOptions DescribeOptionsFromConfig(const config::Config& c);

/// slam.submap_anchor as the submap builder's anchor (the pipeline and `glossy vocab build`
/// build the same clouds).
[[nodiscard]] submap::Anchor SubmapAnchorFromConfig(const config::Config& c) noexcept;

/// Dead reckoning's fault handling from the configuration (hal.dvl_rate_hz,
/// slam.attitude_spike_deg, slam.frozen_depth_readings): the pipeline's and the tools' alike.
[[nodiscard]] nav::FaultOptions DeadReckoningFaultsFromConfig(const config::Config& c) noexcept;

}  // namespace glossy::mission
