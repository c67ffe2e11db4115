// SPDX-License-Identifier: MIT
#include "planning/nbv.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "geometry/se3.hpp"
#include "hal/sonar_geometry.hpp"

namespace glossy::planning {
namespace {

double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

}  // namespace

std::size_t NbvPlanner::RequiredBytes(const NbvOptions& o, std::size_t map_cells) noexcept {
  return o.max_nodes * (sizeof(TreeNode) + 2 * sizeof(std::int32_t)) +
         map_cells * sizeof(std::uint32_t) + 4 * 64;
}

Status NbvPlanner::Init(alloc::Arena& arena, const NbvOptions& o, const mapping::GlobalMap& map) {
  if (o.max_nodes < 2 || o.extension_m <= 0 || o.iterations < 1 || o.beam_stride < 1) {
    return Status::Error(ErrorCode::kInvalidArgument, "planner: bad options");
  }
  const mapping::GlobalMapOptions& m = map.Options();
  const double lo = std::max(o.min_z_m, m.volume_min_m.z());
  const double hi = std::min(o.max_z_m, m.volume_max_m.z());
  if (!(lo <= hi)) {  // also NaN limits
    return Status::Error(ErrorCode::kInvalidArgument,
                         "planner: depth limits [%g, %g] m leave nothing of the map volume's "
                         "z range [%g, %g] m",
                         o.min_z_m, o.max_z_m, m.volume_min_m.z(), m.volume_max_m.z());
  }
  z_lo_ = lo;
  z_hi_ = hi;
  options_ = o;
  map_ = &map;
  GLOSSY_RETURN_IF_ERROR(nodes_.Init(arena, o.max_nodes));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(order_, o.max_nodes));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(depth_, o.max_nodes));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(stamp_, map.Size()));
  std::fill(stamp_.begin(), stamp_.end(), 0U);
  epoch_ = 0;
  rng_.seed(o.seed);
  return Status::Ok();
}

void NbvPlanner::Reset(const PlanPose& root) {
  nodes_.Clear();
  TreeNode n;
  n.pose = root;
  (void)nodes_.PushBack(n);
  root_ = 0;
  best_ = -1;
}

// Makes `node` the root by reversing the parent links on its path to the old root.
void NbvPlanner::Reroot(std::int32_t node) {
  std::int32_t prev = -1, cur = node;
  while (cur >= 0) {
    const std::int32_t next = nodes_[static_cast<std::size_t>(cur)].parent;
    nodes_[static_cast<std::size_t>(cur)].parent = prev;
    prev = cur;
    cur = next;
  }
  root_ = node;
}

void NbvPlanner::Recompute() {
  const std::size_t n = nodes_.size();
  // Depth of every node (memoised walk to the root), then nodes in order of depth.
  for (std::size_t i = 0; i < n; ++i) depth_[i] = -1;
  depth_[static_cast<std::size_t>(root_)] = 0;
  std::int32_t max_depth = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::int32_t d = 0, cur = static_cast<std::int32_t>(i);
    while (depth_[static_cast<std::size_t>(cur)] < 0) {
      cur = nodes_[static_cast<std::size_t>(cur)].parent;
      ++d;
    }
    const std::int32_t base = depth_[static_cast<std::size_t>(cur)];
    cur = static_cast<std::int32_t>(i);
    while (depth_[static_cast<std::size_t>(cur)] < 0) {
      depth_[static_cast<std::size_t>(cur)] = base + d--;
      cur = nodes_[static_cast<std::size_t>(cur)].parent;
    }
    max_depth = std::max(max_depth, depth_[i]);
  }
  std::size_t k = 0;
  for (std::int32_t d = 0; d <= max_depth; ++d) {
    for (std::size_t i = 0; i < n; ++i) {
      if (depth_[i] == d) order_[k++] = static_cast<std::int32_t>(i);
    }
  }
  for (std::size_t j = 0; j < n; ++j) {
    TreeNode& t = nodes_[static_cast<std::size_t>(order_[j])];
    if (t.parent < 0) {
      t.cost = 0;
      t.value = 0;
      t.gain = 0;
      t.dead = false;
      continue;
    }
    const TreeNode& p = nodes_[static_cast<std::size_t>(t.parent)];
    t.dead = t.dead || p.dead;
    t.cost = p.cost + (t.pose.position - p.pose.position).norm();
    t.value = p.value + t.gain * std::exp(-options_.lambda * t.cost);
  }
}

std::int32_t NbvPlanner::Nearest(const Eigen::Vector3d& p) const noexcept {
  std::int32_t best = -1;
  double best_d = 0;
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (nodes_[i].dead) continue;
    const double d = (nodes_[i].pose.position - p).squaredNorm();
    if (best < 0 || d < best_d) {
      best = static_cast<std::int32_t>(i);
      best_d = d;
    }
  }
  return best;
}

std::int32_t NbvPlanner::Best() const noexcept {
  std::int32_t best = -1;
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (static_cast<std::int32_t>(i) == root_ || nodes_[i].dead) continue;
    if (best < 0 || nodes_[i].value > nodes_[static_cast<std::size_t>(best)].value)
      best = static_cast<std::int32_t>(i);
  }
  return best;
}

void NbvPlanner::BeginGain() noexcept {
  if (++epoch_ == 0) {  // wrapped: clear the stamps once every 2^32 evaluations
    std::fill(stamp_.begin(), stamp_.end(), 0U);
    epoch_ = 1;
  }
}

void NbvPlanner::SweepPose(const PlanPose& pose, std::uint32_t& count) noexcept {
  const hal::SonarFan& fan = options_.fan;
  const geometry::Pose3 vehicle{geometry::FromEulerZYX(0, 0, pose.yaw_rad), pose.position};
  const geometry::Pose3 sonar = vehicle * hal::MountPose(fan);
  for (int i = 0; i < fan.beam_count; i += options_.beam_stride) {
    const Eigen::Vector3d dir = sonar.R * hal::BeamDirection(fan, i);
    ++stats_.gain_rays;
    map_->Traverse(sonar.t, dir, fan.max_range_m, [&](std::size_t cell) {
      const mapping::Occupancy o = map_->Observed(cell);
      if (o == mapping::Occupancy::kOccupied) return false;  // the beam stops at a surface
      if (o == mapping::Occupancy::kUnknown && stamp_[cell] != epoch_) {
        stamp_[cell] = epoch_;
        ++count;
      }
      return true;
    });
  }
}

std::uint32_t NbvPlanner::EdgeGain(const PlanPose& a, const PlanPose& b) noexcept {
  const PlanPose path[2] = {a, b};
  return PathGain(path);
}

std::uint32_t NbvPlanner::PathGain(std::span<const PlanPose> path) noexcept {
  BeginGain();
  std::uint32_t count = 0;
  const double spacing = std::max(1e-3, options_.speed_mps * options_.scan_period_s);
  for (std::size_t e = 0; e + 1 < path.size(); ++e) {
    const double length = (path[e + 1].position - path[e].position).norm();
    const int scans = std::max(1, static_cast<int>(std::ceil(length / spacing)));
    // Scans at the edge's end included, its start excluded (the previous edge's end).
    for (int s = 1; s <= scans; ++s) {
      SweepPose(Interpolate(path[e], path[e + 1], static_cast<double>(s) / scans), count);
    }
  }
  return count;
}

void NbvPlanner::Grow(CollisionChecker& cc, NbvStep& step) {
  const mapping::GlobalMapOptions& m = map_->Options();
  double running_best = 0;
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    running_best = std::max(running_best, nodes_[i].value);
  for (int it = 0; (it < options_.iterations ||
                    (running_best < options_.min_gain && it < options_.max_iterations)) &&
                   nodes_.size() < nodes_.capacity();
       ++it) {
    ++stats_.samples;
    // x and y over the map volume, z within the depth limits (the water column the vehicle may
    // use): varying the depth is how the vertical fan sweeps what lies above and below it.
    Eigen::Vector3d target;
    for (int a = 0; a < 2; ++a)
      target[a] = m.volume_min_m[a] + Uniform(rng_) * (m.volume_max_m[a] - m.volume_min_m[a]);
    target[2] = z_lo_ + Uniform(rng_) * (z_hi_ - z_lo_);
    const std::int32_t near = Nearest(target);
    const TreeNode& parent = nodes_[static_cast<std::size_t>(near)];
    Eigen::Vector3d dir = target - parent.pose.position;
    const double dist = dir.norm();
    if (dist < 1e-6) continue;
    // Extend by up to extension_m; when blocked, halve the step down to two voxels, and last
    // try turning on the spot (a hovering vehicle's rotation sweeps the fan too).
    PlanPose pose;
    pose.yaw_rad = -std::numbers::pi + 2 * std::numbers::pi * Uniform(rng_);
    double reach = std::min(dist, options_.extension_m);
    bool free = false;
    // New nodes' depth is kept within the limits: a no-op from a parent inside them (the step
    // is a convex combination), a move into them from a root outside (the start).
    const auto within = [&](Eigen::Vector3d p) {
      p.z() = std::clamp(p.z(), z_lo_, z_hi_);
      return p;
    };
    for (;;) {
      pose.position = within(parent.pose.position + reach / dist * dir);
      if (cc.CheckEdge(parent.pose, pose) == Blocked::kNo) {
        free = true;
        break;
      }
      if (reach <= 2 * map_->Resolution()) break;
      reach *= 0.5;
    }
    if (!free) {
      pose.position = within(parent.pose.position);
      free = cc.CheckEdge(parent.pose, pose) == Blocked::kNo;
    }
    if (!free) {
      ++stats_.blocked_edges;
      continue;
    }
    TreeNode node;
    node.pose = pose;
    node.parent = near;
    node.gain = EdgeGain(parent.pose, pose);
    node.cost = parent.cost + (pose.position - parent.pose.position).norm();
    node.value = parent.value + node.gain * std::exp(-options_.lambda * node.cost);
    running_best = std::max(running_best, node.value);
    (void)nodes_.PushBack(node);
    ++step.added;
  }
}

std::int32_t NbvPlanner::CheckedBest(CollisionChecker& cc) {
  // The best branch, its edges re-checked against the current map (kept edges were checked
  // against an older one): a blocked edge kills its subtree and the next best is taken.
  std::int32_t best = -1;
  for (;;) {
    best = Best();
    if (best < 0 || nodes_[static_cast<std::size_t>(best)].value < options_.min_gain) break;
    bool blocked = false;
    for (std::int32_t cur = best; nodes_[static_cast<std::size_t>(cur)].parent >= 0;
         cur = nodes_[static_cast<std::size_t>(cur)].parent) {
      TreeNode& t = nodes_[static_cast<std::size_t>(cur)];
      if (cc.CheckEdge(nodes_[static_cast<std::size_t>(t.parent)].pose, t.pose) != Blocked::kNo) {
        t.dead = true;
        blocked = true;
        ++stats_.dead_edges;
      }
    }
    if (!blocked) break;
    Recompute();
  }
  return best;
}

NbvStep NbvPlanner::Plan(const PlanPose& current, CollisionChecker& cc) {
  ++stats_.calls;
  NbvStep step;
  // Keep the tree when the vehicle is where the last call sent it; otherwise start again.
  const std::int32_t here = nodes_.size() == 0 ? -1 : Nearest(current.position);
  if (here < 0 ||
      (nodes_[static_cast<std::size_t>(here)].pose.position - current.position).norm() > 0.3) {
    Reset(current);
  } else {
    Reroot(here);
    nodes_[static_cast<std::size_t>(here)].pose = current;
    // A kept node outside the depth limits (the old root: where the vehicle started, above the
    // shallowest allowed depth) is not a place to go back to: it dies with its subtree.
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
      const double z = nodes_[i].pose.position.z();
      if (static_cast<std::int32_t>(i) != here && (z < z_lo_ - 1e-9 || z > z_hi_ + 1e-9))
        nodes_[i].dead = true;
    }
    if (nodes_.size() + static_cast<std::size_t>(options_.iterations) > nodes_.capacity()) {
      // Full: keep only the root (the tree regrows around the vehicle).
      ++stats_.capacity_resets;
      Reset(current);
    }
  }
  if (cc.CheckPose(current) != Blocked::kNo) {
    // The vehicle sits where the map says it cannot be (e.g. unobserved water around it): no
    // edge could leave it. Say so instead of claiming that exploration is complete.
    step.start_blocked = true;
    step.next = current;
    step.nodes = nodes_.size();
    return step;
  }
  // The map changed since the gains were computed. As Bircher et al. do, the rest of the
  // previous best branch is re-evaluated against the new map; every other kept edge is kept for
  // its geometry (extension, revisit paths) with its stale gain dropped.
  for (std::size_t i = 0; i < nodes_.size(); ++i) nodes_[i].gain = 0;
  if (best_ >= 0 && static_cast<std::size_t>(best_) < nodes_.size()) {
    for (std::int32_t cur = best_; nodes_[static_cast<std::size_t>(cur)].parent >= 0;
         cur = nodes_[static_cast<std::size_t>(cur)].parent) {
      TreeNode& t = nodes_[static_cast<std::size_t>(cur)];
      t.gain = EdgeGain(nodes_[static_cast<std::size_t>(t.parent)].pose, t.pose);
    }
  }
  Recompute();
  Grow(cc, step);
  const std::uint64_t dead_before = stats_.dead_edges;
  std::int32_t best = CheckedBest(cc);
  if ((best < 0 || nodes_[static_cast<std::size_t>(best)].value < options_.min_gain) &&
      stats_.dead_edges > dead_before) {
    // Nothing worth going to is left, and kept edges died on the way: the new nodes may have
    // hung off kept ones that the grown map now blocks (and died with them). Begin again from
    // the vehicle alone, where the start check passed, before calling exploration complete.
    ++stats_.regrown;
    Reset(current);
    Recompute();
    step.added = 0;  // the nodes of the first growth are gone with the tree
    Grow(cc, step);
    best = CheckedBest(cc);
  }
  best_ = best;
  step.nodes = nodes_.size();
  step.best_node = best;
  step.best_value = best < 0 ? 0 : nodes_[static_cast<std::size_t>(best)].value;
  step.complete = best < 0 || step.best_value < options_.min_gain;
  step.next = current;
  if (!step.complete) {
    std::int32_t cur = best;
    while (nodes_[static_cast<std::size_t>(cur)].parent != root_)
      cur = nodes_[static_cast<std::size_t>(cur)].parent;
    step.next = nodes_[static_cast<std::size_t>(cur)].pose;
  }
  return step;
}

Status ClampDepth(NbvOptions& o, double surface_z_m, double floor_z_m, double margin_m,
                  double box_height_m) noexcept {
  const double clearance = margin_m + 0.5 * box_height_m;
  const double lo = std::max(o.min_z_m, surface_z_m + clearance);
  const double hi = std::min(o.max_z_m, floor_z_m - clearance);
  if (!(lo <= hi)) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "planner: depth limits [%g, %g] m and the water column [%g, %g] m less "
                         "%g m clearance leave no depth to plan at",
                         o.min_z_m, o.max_z_m, surface_z_m, floor_z_m, clearance);
  }
  o.min_z_m = lo;
  o.max_z_m = hi;
  return Status::Ok();
}

Status NbvPlanner::RevisitPath(const PlanPose& candidate, CollisionChecker& cc,
                               alloc::FixedVector<PlanPose>& out, int* tree_edges) noexcept {
  return RevisitPath(std::span<const PlanPose>(&candidate, 1), cc, out, tree_edges);
}

Status NbvPlanner::RevisitPath(std::span<const PlanPose> goal, CollisionChecker& cc,
                               alloc::FixedVector<PlanPose>& out, int* tree_edges) noexcept {
  out.Clear();
  if (goal.empty()) return Status::Error(ErrorCode::kInvalidArgument, "revisit: no goal pose");
  if (nodes_.size() == 0)
    return Status::Error(ErrorCode::kFailedPrecondition, "revisit: no tree yet");
  const std::int32_t target = Nearest(goal[0].position);
  // Walk from the target up to the root, then emit in root-first order.
  std::size_t length = 0;
  for (std::int32_t cur = target; cur >= 0; cur = nodes_[static_cast<std::size_t>(cur)].parent)
    ++length;
  if (length + goal.size() > out.capacity()) {
    return Status::Error(ErrorCode::kCapacityExceeded, "revisit: path of %zu poses, room for %zu",
                         length + goal.size(), out.capacity());
  }
  (void)out.Resize(length);  // capacity checked above
  std::size_t k = length;
  for (std::int32_t cur = target; cur >= 0; cur = nodes_[static_cast<std::size_t>(cur)].parent) {
    out[--k] = nodes_[static_cast<std::size_t>(cur)].pose;
  }
  for (const PlanPose& g : goal) {
    const PlanPose& last = out[out.size() - 1];
    if ((g.position - last.position).norm() > 1e-6 ||
        std::fabs(geometry::WrapAngle(g.yaw_rad - last.yaw_rad)) > 1e-6) {
      (void)out.PushBack(g);  // capacity checked above
    }
  }
  if (tree_edges != nullptr) *tree_edges = static_cast<int>(length) - 1;
  for (std::size_t e = 0; e + 1 < out.size(); ++e) {
    const Blocked b = cc.CheckEdge(out[e], out[e + 1]);
    if (b != Blocked::kNo) {
      return Status::Error(ErrorCode::kUnavailable, "revisit: edge %zu of %zu is blocked (%s)", e,
                           out.size() - 1,
                           b == Blocked::kOccupied  ? "occupied"
                           : b == Blocked::kUnknown ? "unknown space"
                                                    : "outside the volume");
    }
  }
  return Status::Ok();
}

}  // namespace glossy::planning
