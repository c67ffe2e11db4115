// SPDX-License-Identifier: MIT
#pragma once

#include "config/config.hpp"
#include "features/describe.hpp"

namespace glossy::mission {

/// The submap description settings from the configuration's "features" block: normal_radius_m,
/// harris_radius_m, harris_threshold and shot_radius_m (the other Harris3D settings keep PCL's
/// defaults: the HARRIS response, non-maximum suppression, refinement).
[[nodiscard]] features::DescribeOptions DescribeOptionsFromConfig(const config::Config& c);

}  // namespace glossy::mission
