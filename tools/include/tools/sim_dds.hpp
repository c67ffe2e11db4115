// SPDX-License-Identifier: MIT
#pragma once

#include <string>

#include "config/config.hpp"
#include "hal/messages.hpp"
#include "hal/sim/sim_hal.hpp"

namespace glossy::tools {

/// How the vehicle process runs.
struct SimDdsOptions {
  double time_scale = 1.0;       ///< Simulated seconds per wall-clock second.
  double wait_subscriber_s = 0;  ///< Wait up to this long for a sonar subscriber first.
  std::string record;            ///< Optional log of what the vehicle published.
};

/// `glossy sim --dds`: the simulated vehicle as a separate process on DDS (loopback config).
int RunSimDds(const config::Config& c, const hal::sim::World& world, hal::sim::SimOptions o,
              const hal::Trajectory& plan, const SimDdsOptions& dds);

}  // namespace glossy::tools
