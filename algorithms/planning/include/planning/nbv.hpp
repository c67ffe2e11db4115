// SPDX-License-Identifier: MIT
// Next-best-view exploration (Bircher et al. [1], ARCHITECTURE.md §4.9) and the revisit paths of
// Algorithm 1: an RRT grown from the current pose in the map volume (extension 1.5 m, heading
// sampled), edge gains counted as the distinct unknown voxels the sonar fan sweeps along the
// edge, node value = parent's value + gain · exp(−λ · path length). The best branch's first edge
// is executed; the tree is kept, re-rooted at the new pose, for the next call and for revisit
// paths. All memory comes from an arena.
#pragma once

#include <cstdint>
#include <limits>
#include <random>
#include <span>

#include "alloc/arena.hpp"
#include "alloc/fixed_vector.hpp"
#include "hal/messages.hpp"
#include "mapping/global_map.hpp"
#include "planning/collision.hpp"

namespace glossy::planning {

/// Planner settings (planner.* of the configuration, the sonar fan of hal.sonar).
struct NbvOptions {
  double extension_m = 1.5;  ///< Table III RRT extension.
  int iterations = 30;       ///< New samples per call.
  int max_iterations = 300;  ///< While no branch beats min_gain, keep sampling up to this.
  double lambda = 0.5;       ///< Discount per metre of path (Bircher's λ).
  double min_gain = 20;      ///< Exploration is complete below this branch value.
  double speed_mps = 0.5;    ///< Virtual velocity: with scan_period_s, the scan spacing.
  double scan_period_s = 0.1;
  int beam_stride = 4;  ///< Every n-th beam of the fan is cast for gains.
  hal::SonarFan fan;
  std::size_t max_nodes = 2000;  ///< capacities.rrt_max_nodes.
  std::uint64_t seed = 1;
  /// Depth limits of the vehicle's centre (world z, down): RRT targets are sampled in
  /// [min_z_m, max_z_m] ∩ the map volume, and every node the tree grows lies in it. The
  /// defaults (±∞) leave the map volume's z range; NbvOptionsFromConfig and ClampDepth set them.
  double min_z_m = -std::numeric_limits<double>::infinity();
  double max_z_m = std::numeric_limits<double>::infinity();
};

/// Intersects the depth limits of `o` with a water column (a world's surface and floor, e.g.
/// hal::sim::WaterColumn): the vehicle's centre stays `margin_m` + `box_height_m` / 2 below the
/// surface and above the floor. When nothing of the limits would remain, `o` is left unchanged
/// and the error names both ranges.
[[nodiscard]] Status ClampDepth(NbvOptions& o, double surface_z_m, double floor_z_m,
                                double margin_m, double box_height_m) noexcept;

/// One tree node: a vehicle pose reached from its parent by a straight, collision-free edge.
struct TreeNode {
  PlanPose pose;
  std::int32_t parent = -1;  ///< -1 for the root.
  double gain = 0;           ///< Unknown voxels swept by the edge from the parent.
  double cost = 0;           ///< Path length from the root, m.
  double value = 0;          ///< Bircher's accumulated discounted gain.
  bool dead = false;         ///< The edge from the parent became blocked (or the parent is dead).
};

/// The result of one planning call.
struct NbvStep {
  bool complete = false;       ///< No branch worth more than min_gain: exploration is done.
  bool start_blocked = false;  ///< The vehicle's own pose is not free in the map: no plan.
  PlanPose next;               ///< First edge of the best branch: the pose to go to.
  double best_value = 0;
  std::int32_t best_node = -1;
  std::size_t nodes = 0;
  int added = 0;  ///< Nodes added by this call.
};

/// Counters.
struct NbvStats {
  std::uint64_t calls = 0;
  std::uint64_t samples = 0;
  std::uint64_t blocked_edges = 0;
  std::uint64_t capacity_resets = 0;  ///< Tree pruned to its best branch when full.
  std::uint64_t dead_edges = 0;       ///< Kept edges found blocked by the grown map.
  /// Calls that found no branch worth min_gain after kept edges died in them: the tree began
  /// again at the vehicle and grew once more.
  std::uint64_t regrown = 0;
  std::uint64_t gain_rays = 0;
};

/// The planner.
class NbvPlanner {
 public:
  /// Arena bytes Init needs.
  static std::size_t RequiredBytes(const NbvOptions& o, std::size_t map_cells) noexcept;
  /// Takes storage for the tree and the gain scratch from `arena`.
  [[nodiscard]] Status Init(alloc::Arena& arena, const NbvOptions& o,
                            const mapping::GlobalMap& map);

  /// Re-roots (or starts) the tree at `current`, grows it, and returns the first edge of the best
  /// branch. Collision checks use `cc`, which must be up to date with the map.
  NbvStep Plan(const PlanPose& current, CollisionChecker& cc);

  /// GETSENSORINFOGAIN for one edge: distinct unknown voxels the fan sweeps from a to b.
  std::uint32_t EdgeGain(const PlanPose& a, const PlanPose& b) noexcept;
  /// GETSENSORINFOGAIN along a path (voxels counted once over the whole path).
  std::uint32_t PathGain(std::span<const PlanPose> path) noexcept;

  /// GETREVISITTRAJECTORY: from the root (the current pose) along tree edges to the node nearest
  /// `candidate`, then straight to `candidate`; every edge collision-checked. Fills `out` with
  /// the waypoints (root first) and `tree_edges` with the tree edges reused.
  [[nodiscard]] Status RevisitPath(const PlanPose& candidate, CollisionChecker& cc,
                                   alloc::FixedVector<PlanPose>& out, int* tree_edges) noexcept;
  /// The same to `goal`'s first pose, then through the rest of `goal` in order (a revisit that
  /// flies a submap's sweep again); every edge collision-checked. `goal` must not be empty.
  [[nodiscard]] Status RevisitPath(std::span<const PlanPose> goal, CollisionChecker& cc,
                                   alloc::FixedVector<PlanPose>& out, int* tree_edges) noexcept;

  /// The tree (index 0 … size-1; the root is Root()).
  [[nodiscard]] std::span<const TreeNode> Nodes() const noexcept {
    return {nodes_.data(), nodes_.size()};
  }
  [[nodiscard]] std::int32_t Root() const noexcept { return root_; }
  [[nodiscard]] const NbvStats& Stats() const noexcept { return stats_; }

 private:
  void Reset(const PlanPose& root);
  void Reroot(std::int32_t node);
  void Recompute();  // cost and value of every node, top-down
  std::int32_t Nearest(const Eigen::Vector3d& p) const noexcept;  // alive nodes only
  std::int32_t Best() const noexcept;
  // Samples new nodes (options_.iterations, up to max_iterations while no branch is worth
  // min_gain); counts them in step.added.
  void Grow(CollisionChecker& cc, NbvStep& step);
  // The best alive branch whose edges are all free in the current map (blocked edges die with
  // their subtrees), or −1.
  std::int32_t CheckedBest(CollisionChecker& cc);
  void BeginGain() noexcept;
  void SweepPose(const PlanPose& pose, std::uint32_t& count) noexcept;

  NbvOptions options_;
  const mapping::GlobalMap* map_ = nullptr;
  alloc::FixedVector<TreeNode> nodes_;
  std::span<std::int32_t> order_, depth_;
  std::span<std::uint32_t> stamp_;
  std::uint32_t epoch_ = 0;
  double z_lo_ = 0, z_hi_ = 0;  // the depth limits within the map volume
  std::int32_t root_ = -1;
  std::int32_t best_ = -1;
  std::mt19937_64 rng_;
  NbvStats stats_;
};

}  // namespace glossy::planning
