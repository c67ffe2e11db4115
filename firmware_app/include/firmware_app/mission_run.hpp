// SPDX-License-Identifier: MIT
// A whole mission in lockstep (glossyd --hal sim | replay): the simulator (or the log) steps
// only when the pipeline asks for the next sample, and the back end finishes before the
// mission's time goes on, so a simulated mission is a function of (configuration, world, seed)
// and a replay of a log reproduces the mission that recorded it. Ground truth (the simulator's,
// or the log's) goes to evaluation code here, never to the pipeline. Outputs
// (docs/mission-outputs.md), each written to a temporary name and renamed: map.ply, map_truth.ply,
// map.bt, trajectory_{estimated,deadreckoning,truth}.tum, graph.g2o, events.jsonl, metrics.json and
// timings.json (wall-clock figures, kept apart so that metrics.json is reproducible byte for
// byte).
#pragma once

#include <csignal>
#include <cstdint>
#include <optional>
#include <string>

#include "alloc/memory_plan.hpp"
#include "config/config.hpp"
#include "firmware_app/checkpoint.hpp"

namespace glossy::firmware_app {

/// How glossyd runs a simulated mission.
struct MissionRunOptions {
  std::string out_dir;   ///< Created if missing.
  bool progress = true;  ///< A line per submap on stderr.
  /// Paces the simulator at this many times wall-clock speed (1: real time, as a vehicle
  /// delivers data); 0: as fast as the pipeline goes (lockstep, the default).
  double time_scale = 0;
  /// The backend on its own HAL thread (docs/runtime.md); false: the mission thread drives it
  /// itself (the reference a threaded lockstep mission is tested against).
  bool threads = true;
  /// After the mission, keep the status server up this long (SIGINT/SIGTERM ends it sooner).
  double linger_s = 0;
  /// When set, every sample received, command sent and item of ground truth is written to
  /// this log (docs/log-format.md), flushed after each submap.
  std::string record_log;
  /// Resuming (glossyd --resume): the checkpoint the rebuilt mission must meet; the run is
  /// lockstep and out_dir is the mission's directory.
  std::optional<Checkpoint> resume;
  /// The process's resident bytes before the memory plan was reserved (ResidentBytes): with
  /// the plan's budget, what the resident memory sampled after each submap is judged against
  /// (timings.json `memory`).
  std::size_t rss_before_plan_bytes = 0;
};

/// The configuration's hash with what cannot change a lockstep mission's decisions at fixed
/// values (hal.backend, hal.replay_file, hal.replay_speed, web.*, memory.*, queues.*,
/// mission.silence_timeout_s): what glossyd writes in a log's header, so that a replay of the
/// recording's configuration has the same hash.
[[nodiscard]] std::uint64_t MissionConfigHash(const config::Config& config);

/// Runs the mission of `config` (hal.backend sim or replay, hal.world_file, hal.seed,
/// hal.replay_file, policy.method, mission.submaps) with
/// memory from `plan` (planned by PlanMemory and reserved, not yet sealed: the run seals it
/// once everything is set up). Ends after mission.submaps submaps, when exploration is
/// complete, after mission.max_duration_s of simulated time, or when `stop` becomes non-zero
/// (SIGINT, SIGTERM); writes its outputs in every case. Returns the process exit code (0, or 1
/// when set-up or writing failed, with the reason on stderr). A replay compares every command
/// it sends with the log's and writes replay.json (docs/mission-outputs.md).
int RunMission(const config::Config& config, alloc::MemoryPlan& plan,
               const MissionRunOptions& options, const volatile std::sig_atomic_t& stop);

}  // namespace glossy::firmware_app
