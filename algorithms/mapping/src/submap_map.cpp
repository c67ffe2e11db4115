// SPDX-License-Identifier: MIT
#include "mapping/submap_map.hpp"

#include <algorithm>

#include "submap/submap_builder.hpp"

namespace glossy::mapping {
namespace {

bool KeyLess(const octomap::OcTreeKey& a, const octomap::OcTreeKey& b) {
  if (a[0] != b[0]) return a[0] < b[0];
  if (a[1] != b[1]) return a[1] < b[1];
  return a[2] < b[2];
}

octomap::point3d ToPoint(const Eigen::Vector3d& v) {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

}  // namespace

SubmapMap::SubmapMap(double resolution_m) : tree_(resolution_m) {
  // No clamping: a submap's log-odds are the plain sum of its scans' evidence, so the global
  // map's sum over submaps is the sum over all scans, whatever the order (clamping would make
  // the fused map depend on how scans were grouped into submaps).
  tree_.setClampingThresMin(1e-6);
  tree_.setClampingThresMax(1.0 - 1e-6);
  free_.reserve(1 << 14);
  occupied_.reserve(hal::kMaxBeams);
}

void SubmapMap::Clear() {
  tree_.clear();
  scans_ = 0;
}

void SubmapMap::InsertScan(const hal::SonarScan& scan, const geometry::Pose3& sonar_in_base) {
  free_.clear();
  occupied_.clear();
  const Eigen::Vector3d origin = sonar_in_base.t;
  const octomap::point3d o = ToPoint(origin);
  const int n = std::min<int>(scan.fan.beam_count, hal::kMaxBeams);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d dir = sonar_in_base.R * submap::BeamDirection(scan.fan, i);
    const float r = scan.range_m[static_cast<std::size_t>(i)];
    const bool hit = r != hal::SonarScan::kNoReturn;
    const Eigen::Vector3d end = origin + (hit ? static_cast<double>(r) : scan.fan.max_range_m) * dir;
    // computeRayKeys gives the voxels from the origin up to, not including, the end voxel.
    if (tree_.computeRayKeys(o, ToPoint(end), ray_)) {
      free_.insert(free_.end(), ray_.begin(), ray_.end());
    }
    octomap::OcTreeKey key;
    if (tree_.coordToKeyChecked(ToPoint(end), key)) {
      if (hit) occupied_.push_back(key);
      else free_.push_back(key);  // a max-range beam clears its last voxel too: no hit
    }
  }
  std::sort(free_.begin(), free_.end(), KeyLess);
  free_.erase(std::unique(free_.begin(), free_.end()), free_.end());
  std::sort(occupied_.begin(), occupied_.end(), KeyLess);
  occupied_.erase(std::unique(occupied_.begin(), occupied_.end()), occupied_.end());
  // A voxel both crossed and hit in one scan counts as hit (OctoMap's own rule).
  for (const octomap::OcTreeKey& k : free_) {
    if (!std::binary_search(occupied_.begin(), occupied_.end(), k, KeyLess)) {
      tree_.updateNode(k, false, false);
    }
  }
  for (const octomap::OcTreeKey& k : occupied_) tree_.updateNode(k, true, false);
  ++scans_;
}

void SubmapMap::InsertVehicle(const geometry::Pose3& vehicle_in_base, const Eigen::Vector3d& size_m) {
  // The box's axis-aligned bound, cell by cell: the same region the collision checker demands
  // to be known around the vehicle.
  const double res = tree_.getResolution();
  const Eigen::Vector3d half = vehicle_in_base.R.cwiseAbs() * (0.5 * size_m);
  const Eigen::Vector3i lo = ((vehicle_in_base.t - half) / res).array().floor().cast<int>();
  const Eigen::Vector3i hi = ((vehicle_in_base.t + half) / res).array().floor().cast<int>();
  for (int z = lo.z(); z <= hi.z(); ++z) {
    for (int y = lo.y(); y <= hi.y(); ++y) {
      for (int x = lo.x(); x <= hi.x(); ++x) {
        const Eigen::Vector3d c = (Eigen::Vector3d(x, y, z).array() + 0.5) * res;
        octomap::OcTreeKey key;
        if (tree_.coordToKeyChecked(ToPoint(c), key)) tree_.updateNode(key, false, false);
      }
    }
  }
}

Occupancy SubmapMap::State(const Eigen::Vector3d& p) const {
  const octomap::OcTreeNode* node = tree_.search(ToPoint(p));
  if (node == nullptr) return Occupancy::kUnknown;
  return tree_.isNodeOccupied(node) ? Occupancy::kOccupied : Occupancy::kFree;
}

}  // namespace glossy::mapping
