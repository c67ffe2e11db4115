// SPDX-License-Identifier: MIT
// Scripted surveys: the preplanned maneuvers of the paper (used to record logs that train the
// vocabulary), as trajectory commands for SimHal or the vehicle.
#pragma once

#include <string>

#include "hal/messages.hpp"
#include "hal/sim/world.hpp"

namespace glossy::hal::sim {

/// Builds a survey from the start pose of `world`:
/// - "perimeter": a circle around the start, `standoff_m` inside the nearest wall found by
///   horizontal ray casts, facing outwards so the sonar sweeps the walls;
/// - "lawnmower": rows along x spaced `row_spacing_m` across the free extent around the start;
/// - any other value is a JSON file {"speed_mps": s, "waypoints": [[x, y, z, yaw_deg], …]}.
/// Errors name the file and JSON path.
[[nodiscard]] Status MakeSurvey(const std::string& name, const World& world, double speed_mps,
                                hal::Trajectory& out, double standoff_m = 1.5,
                                double row_spacing_m = 1.0);

}  // namespace glossy::hal::sim
