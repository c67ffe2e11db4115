// SPDX-License-Identifier: MIT
// What glossyd publishes for the status server: the snapshot, the per-submap history and the
// map's top view, each behind a status::Publisher (the mission never waits for a reader), with
// the writer's working copies beside them. It lives in the memory plan (line status.board).
#pragma once

#include <array>
#include <cstdint>

#include "alloc/memory_plan.hpp"
#include "alloc/status.hpp"
#include "config/config.hpp"
#include "hal/from_config.hpp"
#include "hal/interfaces.hpp"
#include "nav/dead_reckoning.hpp"
#include "status/history.hpp"
#include "status/publisher.hpp"
#include "status/snapshot.hpp"
#include "web/status_server.hpp"

namespace glossy::firmware_app {

struct StatusBoard {
  static constexpr const char* kLine = "status.board";
  // Served: the snapshot is published by the front end, the history and the top view by the
  // back end.
  status::Publisher<status::Snapshot> snapshot;
  status::Publisher<status::History> history;
  status::Publisher<status::TopView> top_view;
  // The back end's part of the snapshot, published for the front end, which takes the latest
  // one into its own copy (so neither end waits for the other) and adds what moves per scan.
  status::Publisher<status::Snapshot> back_end;
  // The writers' copies, filled and then published.
  status::Snapshot snapshot_draft;  // the front end's
  status::Snapshot back_end_draft;  // the back end's
  status::History history_draft;
  status::TopView top_view_draft;

  [[nodiscard]] web::Sources Sources() const noexcept { return {&snapshot, &history, &top_view}; }
};

/// Plans status.board and, when web.enabled, the status server's lines.
[[nodiscard]] Status PlanStatus(const config::Config& c, alloc::MemoryPlan& plan);

/// Constructs the board in its line (the plan reserved, not sealed).
[[nodiscard]] Result<StatusBoard*> MakeStatusBoard(alloc::MemoryPlan& plan);

/// The memory part of a snapshot: every plan line and the heap allocations after seal.
void FillMemory(const alloc::MemoryPlan& plan, status::Snapshot& s) noexcept;

/// Sensor health from a source's stream counters, ages relative to `now_us` (sensor clock).
void FillStreams(const std::array<hal::StreamStats, hal::kStreamCount>& streams,
                 std::int64_t now_us, status::Snapshot& s) noexcept;

/// Adds to a stream's refusals what the front end refused or flagged of the samples the HAL
/// accepted (after FillStreams; docs/status-api.md): DVL samples without bottom lock (their
/// velocity unused), AHRS spikes (ignored), frozen depth readings, scans without a return (not
/// mapped). And the faults under way at `now_us` (sensor clock), each with its count and
/// duration: dead reckoning holding its velocity, a frozen depth sensor, AHRS spikes in the last
/// second, a sonar without a return for kBlindScans scans in a row (`blank_in_row`), streams
/// silent for longer than `silent_after_s` (per stream, in hal::Stream order) or that have
/// delivered nothing `silent_after_s` into the mission (after FillProgress).
void FillFrontEndFaults(const nav::DeadReckoning& dr, std::uint64_t blank_scans,
                        std::uint64_t blank_in_row, std::int64_t now_us,
                        const std::array<double, hal::kStreamCount>& silent_after_s,
                        status::Snapshot& s) noexcept;

/// When a stream counts as silent: 3 of its nominal periods, at least 1 s.
[[nodiscard]] std::array<double, hal::kStreamCount> SilentAfter(
    const hal::SensorPeriods& periods) noexcept;

/// Scans in a row without a return before the sonar counts as blind (1 s at 10 Hz: open water
/// gives a blank scan now and then).
inline constexpr std::uint64_t kBlindScans = 10;

}  // namespace glossy::firmware_app
