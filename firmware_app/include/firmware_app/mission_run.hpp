// SPDX-License-Identifier: MIT
// A whole simulated mission in lockstep (glossyd --hal sim): the simulator steps only when the
// pipeline asks for the next sample, and the back end finishes before simulated time goes on,
// so the mission is a function of (configuration, world, seed). The simulator's ground truth
// goes to evaluation code here, never to the pipeline. Outputs (docs/mission-outputs.md), each
// written to a temporary name and renamed: map.ply, map_truth.ply, map.bt,
// trajectory_{estimated,deadreckoning,truth}.tum, graph.g2o, events.jsonl, metrics.json and
// timings.json (wall-clock figures, kept apart so that metrics.json is reproducible byte for
// byte).
#pragma once

#include <csignal>
#include <string>

#include "alloc/memory_plan.hpp"
#include "config/config.hpp"

namespace glossy::firmware_app {

/// How glossyd runs a simulated mission.
struct MissionRunOptions {
  std::string out_dir;   ///< Created if missing.
  bool progress = true;  ///< A line per submap on stderr.
  /// Paces the simulator at this many times wall-clock speed (1: real time, as a vehicle
  /// delivers data); 0: as fast as the pipeline goes (lockstep, the default).
  double time_scale = 0;
  /// After the mission, keep the status server up this long (SIGINT/SIGTERM ends it sooner).
  double linger_s = 0;
};

/// Runs the mission of `config` (hal.world_file, hal.seed, policy.method, mission.submaps) with
/// memory from `plan` (planned by PlanMemory and reserved, not yet sealed: the run seals it
/// once everything is set up). Ends after mission.submaps submaps, when exploration is
/// complete, after mission.max_duration_s of simulated time, or when `stop` becomes non-zero
/// (SIGINT, SIGTERM); writes its outputs in every case. Returns the process exit code (0, or 1
/// when set-up or writing failed, with the reason on stderr).
int RunSimMission(const config::Config& config, alloc::MemoryPlan& plan,
                  const MissionRunOptions& options, const volatile std::sig_atomic_t& stop);

}  // namespace glossy::firmware_app
