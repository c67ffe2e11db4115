// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "status/snapshot.hpp"

namespace glossy::status {

/// A base pose as the operator reads it: world position and heading.
struct BasePose {
  double x_m = 0, y_m = 0, z_m = 0, yaw_rad = 0;
};

/// One closed submap as the history shows it (the paper's Fig. 7a and 10 per submap).
struct SubmapPoint {
  std::uint32_t submap = 0;         ///< Its index (0 for the first closed submap).
  double elapsed_s = 0;             ///< Mission time when it closed.
  double u_r = 0, d_sigma_r = 0;    ///< After its back end.
  std::uint32_t loop_closures = 0;  ///< Accepted while it was the newest submap.
  std::uint64_t loop_closures_total = 0;
  Mode mode = Mode::kExplore;        ///< The decision after it.
  std::int32_t revisit_target = -1;  ///< The submap a revisit decision chose (-1: none).
  double observed_fraction = 0;
  double back_end_ms = 0;  ///< Wall-clock time of its whole back end.
  std::array<double, Snapshot::kMaxStages> stage_ms{};
  BasePose estimated;      ///< Its base pose now (re-estimated after every loop closure).
  BasePose dead_reckoned;  ///< Its base pose by dead reckoning (fixed once it closed).
};

/// Per-submap series of a mission. Holds the first kMaxSubmaps closed submaps; later ones are
/// counted in `not_kept` (documented in docs/status-api.md).
struct History {
  static constexpr std::size_t kMaxSubmaps = 256;
  std::uint64_t version = 0;
  double d_sigma_allow = 0;  ///< The revisit threshold U_r = 1 corresponds to.
  std::uint32_t stage_count = 0;
  std::array<Name, Snapshot::kMaxStages> stage_names{};
  std::uint32_t count = 0;     ///< Used entries of `submaps`.
  std::uint64_t not_kept = 0;  ///< Closed submaps beyond kMaxSubmaps.
  std::array<SubmapPoint, kMaxSubmaps> submaps{};
};

/// A top view of the global map: per column of voxels, how many are occupied (saturating at
/// 255), on a grid of at most kMaxCells × kMaxCells (coarser than the map when the map is wider).
struct TopView {
  static constexpr std::size_t kMaxCells = 160;
  std::uint64_t version = 0;
  double min_x_m = 0, min_y_m = 0;  ///< Corner of cell (0, 0).
  double cell_m = 0;                ///< Cell edge.
  std::uint32_t nx = 0, ny = 0;     ///< Cells used along x and y (row-major, y rows).
  std::uint32_t submaps = 0;        ///< Closed submaps fused when it was drawn.
  std::array<std::uint8_t, kMaxCells * kMaxCells> occupied{};
};

static_assert(std::is_trivially_copyable_v<History>, "histories are copied word by word");
static_assert(std::is_trivially_copyable_v<TopView>, "top views are copied word by word");

}  // namespace glossy::status
