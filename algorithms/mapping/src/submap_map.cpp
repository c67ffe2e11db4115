// SPDX-License-Identifier: MIT
#include "mapping/submap_map.hpp"

#include <algorithm>

#include "alloc/checked_size.hpp"
#include "hal/sonar_geometry.hpp"

namespace glossy::mapping {
namespace {

bool KeyLess(const octomap::OcTreeKey& a, const octomap::OcTreeKey& b) {
  if (a[0] != b[0]) return a[0] < b[0];
  if (a[1] != b[1]) return a[1] < b[1];
  return a[2] < b[2];
}

}  // namespace

std::size_t SubmapMap::RequiredBytes(const SubmapMapCapacity& c) noexcept {
  return (alloc::CheckedSize(c.observations) * sizeof(Observation) +
          alloc::CheckedSize(c.ranges) * sizeof(float) + alignof(Observation) + alignof(float))
      .value();
}

struct SubmapMap::TreeCache {
  explicit TreeCache(double resolution_m) : tree(resolution_m) {
    // Clamping widened to ±13.8 log-odds: a voxel's log-odds stay the sum of its observations'
    // evidence unless it is seen the same way in more than about 16 scans.
    tree.setClampingThresMin(1e-6);
    tree.setClampingThresMax(1.0 - 1e-6);
  }
  octomap::OcTree tree;
  std::size_t in_tree = 0;  // observations inserted into tree
  octomap::KeyRay ray;
  std::vector<octomap::OcTreeKey> free, occupied;  // reused per scan
};

SubmapMap::SubmapMap(double resolution_m) noexcept : resolution_m_(resolution_m) {}

SubmapMap::~SubmapMap() = default;

Status SubmapMap::Init(alloc::Arena& arena, const SubmapMapCapacity& c) {
  GLOSSY_RETURN_IF_ERROR(observations_.Init(arena, c.observations));
  return ranges_.Init(arena, c.ranges);
}

bool SubmapMap::InsertScan(const hal::SonarScan& scan,
                           const geometry::Pose3& sonar_in_base) noexcept {
  const auto beams = static_cast<std::uint16_t>(std::min<int>(scan.fan.beam_count, hal::kMaxBeams));
  if (observations_.size() == observations_.capacity() ||
      ranges_.size() + beams > ranges_.capacity()) {
    ++dropped_;
    return false;
  }
  Observation o;
  o.kind = Observation::Kind::kScan;
  o.beams = beams;
  o.first_range = static_cast<std::uint32_t>(ranges_.size());
  o.pose = sonar_in_base;
  o.fan = scan.fan;
  for (std::uint16_t i = 0; i < beams; ++i) (void)ranges_.PushBack(scan.range_m[i]);
  (void)observations_.PushBack(o);
  ++scans_;
  return true;
}

bool SubmapMap::InsertVehicle(const geometry::Pose3& vehicle_in_base,
                              const Eigen::Vector3d& size_m) noexcept {
  Observation o;
  o.kind = Observation::Kind::kVehicle;
  o.pose = vehicle_in_base;
  o.size_m = size_m;
  if (observations_.PushBack(o)) return true;
  ++dropped_;
  return false;
}

bool SubmapMap::InsertVoxel(const Eigen::Vector3d& p, bool occupied) noexcept {
  Observation o;
  o.kind = Observation::Kind::kVoxel;
  o.hit = occupied;
  o.pose.t = p;
  if (observations_.PushBack(o)) return true;
  ++dropped_;
  return false;
}

void SubmapMap::Clear() {
  observations_.Clear();
  ranges_.Clear();
  scans_ = 0;
  ++generation_;
  if (cache_ != nullptr) {  // kept for the next Tree() call, emptied
    cache_->tree.clear();
    cache_->in_tree = 0;
  }
}

const octomap::OcTree& SubmapMap::Tree() const {
  if (cache_ == nullptr) cache_ = std::make_unique<TreeCache>(resolution_m_);
  TreeCache& c = *cache_;
  for (; c.in_tree < observations_.size(); ++c.in_tree) InsertIntoTree(c, observations_[c.in_tree]);
  return c.tree;
}

void SubmapMap::InsertIntoTree(TreeCache& c, const Observation& o) const {
  octomap::OcTree& tree = c.tree;
  switch (o.kind) {
    case Observation::Kind::kVoxel: {
      octomap::OcTreeKey key;
      if (tree.coordToKeyChecked(ToOctomap(o.pose.t), key)) tree.updateNode(key, o.hit, false);
      return;
    }
    case Observation::Kind::kVehicle: {
      // The box's axis-aligned bound, voxel by voxel (OctoMap's keys, as the global map's).
      const Eigen::Vector3d half = o.pose.R.cwiseAbs() * (0.5 * o.size_m);
      const Eigen::Vector3d lo = o.pose.t - half, hi = o.pose.t + half;
      octomap::OcTreeKey from, to;
      if (!tree.coordToKeyChecked(lo.x(), lo.y(), lo.z(), from) ||
          !tree.coordToKeyChecked(hi.x(), hi.y(), hi.z(), to))
        return;
      for (unsigned z = from[2]; z <= to[2]; ++z) {
        for (unsigned y = from[1]; y <= to[1]; ++y) {
          for (unsigned x = from[0]; x <= to[0]; ++x) {
            tree.updateNode(octomap::OcTreeKey(static_cast<octomap::key_type>(x),
                                               static_cast<octomap::key_type>(y),
                                               static_cast<octomap::key_type>(z)),
                            false, false);
          }
        }
      }
      return;
    }
    case Observation::Kind::kScan:
      break;
  }
  c.free.clear();
  c.occupied.clear();
  const octomap::point3d origin = ToOctomap(o.pose.t);
  const std::span<const float> ranges = Ranges(o);
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const Eigen::Vector3d dir = o.pose.R * hal::BeamDirection(o.fan, static_cast<int>(i));
    const bool hit = ranges[i] != hal::SonarScan::kNoReturn;
    const Eigen::Vector3d end =
        o.pose.t + (hit ? static_cast<double>(ranges[i]) : o.fan.max_range_m) * dir;
    // computeRayKeys gives the voxels from the origin up to, not including, the end voxel.
    if (tree.computeRayKeys(origin, ToOctomap(end), c.ray))
      c.free.insert(c.free.end(), c.ray.begin(), c.ray.end());
    octomap::OcTreeKey key;
    if (tree.coordToKeyChecked(ToOctomap(end), key)) {
      if (hit)
        c.occupied.push_back(key);
      else
        c.free.push_back(key);  // a max-range beam clears its last voxel too: no hit
    }
  }
  std::sort(c.free.begin(), c.free.end(), KeyLess);
  c.free.erase(std::unique(c.free.begin(), c.free.end()), c.free.end());
  std::sort(c.occupied.begin(), c.occupied.end(), KeyLess);
  c.occupied.erase(std::unique(c.occupied.begin(), c.occupied.end()), c.occupied.end());
  // A voxel both crossed and hit in one scan counts as hit (OctoMap's own rule).
  for (const octomap::OcTreeKey& k : c.free) {
    if (!std::binary_search(c.occupied.begin(), c.occupied.end(), k, KeyLess))
      tree.updateNode(k, false, false);
  }
  for (const octomap::OcTreeKey& k : c.occupied) tree.updateNode(k, true, false);
}

Occupancy SubmapMap::State(const Eigen::Vector3d& p) const {
  const octomap::OcTree& tree = Tree();
  const octomap::OcTreeNode* node = tree.search(ToOctomap(p));
  if (node == nullptr) return Occupancy::kUnknown;
  return tree.isNodeOccupied(node) ? Occupancy::kOccupied : Occupancy::kFree;
}

}  // namespace glossy::mapping
