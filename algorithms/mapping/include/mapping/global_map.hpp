// SPDX-License-Identifier: MIT
// The global virtual occupancy grid map (Ho et al. [9], ARCHITECTURE.md §4.8): the fusion of all
// submap maps at their current base-pose estimates. A submap contributes its observations
// re-cast in the world grid at its pose (each scan's rays, its vehicle boxes, single voxels),
// with OctoMap's sensor model and per-scan rule, so its log-odds are those a map built from every
// scan at those poses would have; when a pose changes (a loop closure) the submap's old
// contribution is taken out and the new one added, so the result equals a fusion from scratch.
// The map volume (Table III) is a dense grid from an arena, so the worst case is bounded by the
// volume; voxels outside it are rejected and counted. An OctoMap mirror of the grid serves
// export (.bt) and FCL collision checks.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "alloc/arena.hpp"
#include "alloc/status.hpp"
#include "geometry/se3.hpp"
#include "mapping/submap_map.hpp"

namespace octomap {
class OcTree;
class OcTreeKey;
}  // namespace octomap
namespace octomath {
class Vector3;
}  // namespace octomath

namespace glossy::mapping {

namespace internal {
struct OctomapSpace;
}  // namespace internal

/// Volume, resolution and initial free space.
struct GlobalMapOptions {
  Eigen::Vector3d volume_min_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d volume_max_m = Eigen::Vector3d::Zero();
  double resolution_m = 0.15;
  Eigen::Vector3d initial_free_center_m = Eigen::Vector3d::Zero();  ///< The start position.
  Eigen::Vector3d initial_free_size_m = Eigen::Vector3d::Zero();    ///< Table III: 3 × 3 × 4 m.
  std::uint32_t max_submaps = 200;
};

/// Voxel counts in the volume.
struct MapCounts {
  std::uint64_t voxels = 0;  ///< All voxels of the volume.
  std::uint64_t known = 0;   ///< Observed by at least one submap.
  std::uint64_t occupied = 0;
  std::uint64_t free = 0;
  [[nodiscard]] double ObservedFraction() const noexcept {
    return voxels == 0 ? 0.0 : static_cast<double>(known) / static_cast<double>(voxels);
  }
};

/// What fusion did.
struct FusionStats {
  std::uint64_t submaps_fused = 0;  ///< Submaps that contribute now.
  std::uint64_t refusions = 0;      ///< Submaps moved and fused again.
  std::uint64_t rebuilds = 0;       ///< FuseAll batches that rebuilt the grid.
  std::uint64_t voxels_added = 0;   ///< Voxel contributions added (all time).
  std::uint64_t ray_voxels = 0;     ///< Voxels rays crossed before their ends, added (all time).
  std::uint64_t out_of_volume = 0;  ///< Contributions outside the volume, rejected (all time).
};

/// A submap and its (new) base pose, for GlobalMap::FuseAll.
struct SubmapAt {
  std::uint32_t id = 0;
  const SubmapMap* map = nullptr;
  geometry::Pose3 pose;
};

/// The global map.
class GlobalMap {
 public:
  /// Makes OctoMap's key space (FixedHeapBytes on the heap, once); the grid comes with Init.
  GlobalMap();
  ~GlobalMap();
  GlobalMap(const GlobalMap&) = delete;
  GlobalMap& operator=(const GlobalMap&) = delete;

  /// Voxels of the volume of `o`. This and the other sizes below (RequiredBytes, OctreeBound…)
  /// are computed with checked arithmetic: alloc::kSizeOverflow when the true
  /// value does not fit in 64 bits, never a value wrapped modulo 2^64.
  static std::size_t CellCount(const GlobalMapOptions& o) noexcept;
  /// Arena bytes Init needs for `o`.
  static std::size_t RequiredBytes(const GlobalMapOptions& o) noexcept;
  /// Takes the grid from `arena`.
  [[nodiscard]] Status Init(alloc::Arena& arena, const GlobalMapOptions& o);

  /// Fuses submap `id` (0 ≤ id < max_submaps) at `pose`. When it is fused already: if the pose
  /// moved by more than `tol_m` / `tol_rad` it is re-fused there (old contribution out, all its
  /// observations in at `pose`); otherwise only the observations recorded since the last call
  /// are added, at the pose it is fused at. Returns true when the grid changed. `map` must be
  /// the same object each time for a given id and not cleared meanwhile (asserted).
  bool Fuse(std::uint32_t id, const SubmapMap& map, const geometry::Pose3& pose, double tol_m = 0.0,
            double tol_rad = 0.0);
  /// Re-fuses a batch of submaps at new poses (after a loop closure), each as Fuse would. When
  /// more than half of the fused submaps moved, the grid is rebuilt from every fused submap
  /// instead (one pass each rather than out and in for each moved one); the result is the same
  /// voxel for voxel. Returns how many submaps moved or gained observations.
  std::size_t FuseAll(std::span<const SubmapAt> batch, double tol_m = 0.0, double tol_rad = 0.0);
  /// Removes submap `id`'s contribution.
  void Remove(std::uint32_t id, const SubmapMap& map);

  /// Occupancy of the voxel containing world point `p` (unknown outside the volume; a voxel
  /// nobody observed inside the initial free space is free).
  [[nodiscard]] Occupancy State(const Eigen::Vector3d& p) const noexcept;
  /// Occupancy by voxel index (no initial-free-space rule).
  [[nodiscard]] Occupancy Observed(std::size_t index) const noexcept;
  /// The summed log-odds of a voxel and how many observations touched it.
  [[nodiscard]] double LogOdds(std::size_t index) const noexcept { return cells_[index].log_odds; }
  [[nodiscard]] std::int32_t Observations(std::size_t index) const noexcept {
    return cells_[index].observations;
  }
  /// True when `p` lies in the initial free space (and it has not been released).
  [[nodiscard]] bool InInitialFreeSpace(const Eigen::Vector3d& p) const noexcept;
  /// From now on unobserved voxels of the initial free space are unknown like any other: the
  /// assumption that the water around the start is free only gets the mission going, and
  /// anything in it is observed (or not) like everywhere else.
  void ReleaseInitialFreeSpace() noexcept { initial_free_released_ = true; }
  [[nodiscard]] bool InitialFreeSpaceReleased() const noexcept { return initial_free_released_; }
  /// Casts a ray through the grid: the first occupied voxel within `max_range_m`, if any.
  bool CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range_m,
               Eigen::Vector3d* hit) const noexcept;
  /// Visits the voxels a ray crosses, in order, from the origin's voxel for `max_range_m`
  /// (3D DDA); `visit(index)` returns false to stop. Stops at the volume's boundary.
  template <class Visit>
  void Traverse(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double max_range_m,
                Visit&& visit) const noexcept;

  /// Counts of known, occupied and free voxels in the volume.
  [[nodiscard]] const MapCounts& Counts() const noexcept { return counts_; }
  /// Fusion counters.
  [[nodiscard]] const FusionStats& Stats() const noexcept { return stats_; }

  /// Grid geometry.
  [[nodiscard]] bool Index(const Eigen::Vector3d& p, std::size_t& index) const noexcept;
  [[nodiscard]] Eigen::Vector3d Center(std::size_t index) const noexcept;
  [[nodiscard]] std::size_t Size() const noexcept { return cells_.size(); }
  [[nodiscard]] double Resolution() const noexcept { return options_.resolution_m; }
  [[nodiscard]] const GlobalMapOptions& Options() const noexcept { return options_; }

  /// An OctoMap with every known voxel (log-odds of the grid, voxel-aligned), for export and
  /// collision checks; rebuilt only when the grid changed since the last call.
  [[nodiscard]] std::shared_ptr<const octomap::OcTree> Octree();
  /// Writes the OctoMap as .bt (octovis reads it).
  [[nodiscard]] Status WriteBt(const std::string& path);
  /// Writes the centres of occupied voxels as an ASCII PLY point cloud.
  [[nodiscard]] Status WriteOccupiedPly(const std::string& path) const;
  /// The OctoMap mirror (for the status page and the memory plan's map.octree line): its nodes,
  /// the heap it holds (OctreeHeapBytes of its nodes), and the most it held since Init.
  [[nodiscard]] std::size_t OctreeNodes() const noexcept;
  [[nodiscard]] std::size_t OctreeBytes() const noexcept { return octree_bytes_; }
  [[nodiscard]] std::size_t OctreeHighWaterBytes() const noexcept { return octree_high_water_; }

  /// The mirror lives on OctoMap's heap, not in an arena; these bound it for the memory plan.
  /// Worst case for the volume of `o`: every voxel known and none pruned, so the voxels are
  /// the leaves and, level by level up to the root, every inner node that can lie above them
  /// exists.
  static std::size_t OctreeBoundNodes(const GlobalMapOptions& o) noexcept;
  static std::size_t OctreeBoundBytes(const GlobalMapOptions& o) noexcept;
  /// Heap a GlobalMap holds from construction on: OctoMap's key-space tree and key ray.
  static std::size_t FixedHeapBytes() noexcept;

 private:
  struct Cell {
    double log_odds = 0;            // sum of the observations' log-odds (exact: global_map.cpp)
    std::int32_t observations = 0;  // observations that touched it (0 again when all are out)
  };
  static bool Known(const Cell& c) noexcept { return c.observations > 0; }
  struct Fused {
    bool fused = false;
    const SubmapMap* map = nullptr;
    geometry::Pose3 pose;
    std::size_t observations = 0;  // how many of the map's observations are in the grid
    std::uint32_t generation = 0;  // the map's generation then
    std::uint64_t batch_mark = 0;  // the last FuseAll batch that named it
  };
  // Adds (sign +1) or takes out (−1) observations [from, to) of `map` at `pose`.
  void Apply(const SubmapMap& map, std::size_t from, std::size_t to, const geometry::Pose3& pose,
             int sign);
  void ApplyScan(const SubmapMap& map, const Observation& o, const geometry::Pose3& pose, int sign);
  // One observation's evidence for a voxel, once per observation: by cell index, by OctoMap
  // key, by point (the last two reject and count what lies outside the volume).
  void TouchIndex(std::size_t index, float log_odds, int sign) noexcept;
  void TouchKey(const octomap::OcTreeKey& k, float log_odds, int sign) noexcept;
  void TouchPoint(const octomath::Vector3& p, float log_odds, int sign) noexcept;
  // Index of grid cell (x, y, z), each within dims_.
  [[nodiscard]] std::size_t CellIndex(int x, int y, int z) const noexcept {
    return (static_cast<std::size_t>(z) * static_cast<std::size_t>(dims_.y()) +
            static_cast<std::size_t>(y)) *
               static_cast<std::size_t>(dims_.x()) +
           static_cast<std::size_t>(x);
  }
  void NextStamp() noexcept;
  void CountCell(const Cell& c, int delta) noexcept;
  // World voxel key of `p` as OctoMap computes it (floor(p · 1/res)), less OctoMap's offset.
  [[nodiscard]] Eigen::Vector3i Key(const Eigen::Vector3d& p) const noexcept {
    return (inverse_resolution_ * p).array().floor().cast<int>();
  }

  GlobalMapOptions options_;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  Eigen::Vector3i origin_key_ = Eigen::Vector3i::Zero();  // voxel index of cell (0,0,0)
  std::span<Cell> cells_;
  std::span<std::uint32_t> stamps_;  // per voxel, the last observation that touched it
  std::span<Fused> fused_;
  MapCounts counts_;
  FusionStats stats_;
  std::uint32_t stamp_ = 0;
  std::uint64_t batch_mark_ = 0;
  double inverse_resolution_ = 1.0 / 0.15;
  // OctoMap's key arithmetic and ray traversal (internal/octomap_mirror.hpp), made at
  // construction.
  std::unique_ptr<internal::OctomapSpace> octomap_;
  Eigen::Vector3i grid_offset_ = Eigen::Vector3i::Zero();  // OctoMap's key of cell (0,0,0)
  bool dirty_ = true;
  bool initial_free_released_ = false;
  std::shared_ptr<octomap::OcTree> octree_;
  std::size_t octree_bytes_ = 0;
  std::size_t octree_high_water_ = 0;
};

template <class Visit>
void GlobalMap::Traverse(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                         double max_range_m, Visit&& visit) const noexcept {
  const double res = options_.resolution_m;
  Eigen::Vector3i cell;
  for (int a = 0; a < 3; ++a) {
    cell[a] = static_cast<int>(std::floor(inverse_resolution_ * origin[a])) - origin_key_[a];
  }
  Eigen::Vector3i step;
  Eigen::Vector3d t_max, t_delta;
  for (int a = 0; a < 3; ++a) {
    if (dir[a] > 0) {
      step[a] = 1;
      t_max[a] = ((cell[a] + origin_key_[a] + 1) * res - origin[a]) / dir[a];
      t_delta[a] = res / dir[a];
    } else if (dir[a] < 0) {
      step[a] = -1;
      t_max[a] = ((cell[a] + origin_key_[a]) * res - origin[a]) / dir[a];
      t_delta[a] = -res / dir[a];
    } else {
      step[a] = 0;
      t_max[a] = t_delta[a] = 1e300;
    }
  }
  double t = 0;
  while (t <= max_range_m) {
    if ((cell.array() < 0).any() || (cell.array() >= dims_.array()).any()) return;
    if (!visit(CellIndex(cell.x(), cell.y(), cell.z()))) return;
    int a = 0;
    if (t_max[1] < t_max[a]) a = 1;
    if (t_max[2] < t_max[a]) a = 2;
    t = t_max[a];
    t_max[a] += t_delta[a];
    cell[a] += step[a];
  }
}

}  // namespace glossy::mapping
