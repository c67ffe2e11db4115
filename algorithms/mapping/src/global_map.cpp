// SPDX-License-Identifier: MIT
// Exactness of re-fusion: a voxel's log-odds is a sum of OctoMap's two float increments (hit
// +0.847, miss −0.405), one per observation that touched it, summed in double. With fewer than
// 2^28 terms the sums need fewer than double's 53 significant bits, so they are exact and
// independent of order, and taking a submap's contribution out (the same traversal with the
// sign turned) restores the previous sum bit for bit: the re-fusion test checks equality with a
// fusion from scratch, and a voxel whose observations are all taken out is unknown again.
#include "mapping/global_map.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdio>
#include <fstream>
#include <limits>

#include "alloc/checked_size.hpp"
#include "hal/sonar_geometry.hpp"
#include "mapping/internal/octomap_mirror.hpp"

namespace glossy::mapping {
namespace {

bool Moved(const geometry::Pose3& a, const geometry::Pose3& b, double tol_m, double tol_rad) {
  const double dt = (a.t - b.t).norm();
  const double dr = geometry::LogSO3(a.R.transpose() * b.R).norm();
  return dt > tol_m || dr > tol_rad;
}

}  // namespace

namespace {

// Voxel keys floor(min / res) .. ceil(max / res) of one axis as doubles, or false when they are
// not finite or beyond ±2^62 (no map is that large; the sizes below then overflow).
bool AxisKeys(double min_m, double max_m, double res_m, double& lo, double& hi) noexcept {
  lo = std::floor(min_m / res_m);
  hi = std::ceil(max_m / res_m);
  constexpr double kLimit = 4611686018427387904.0;  // 2^62
  return std::fabs(lo) < kLimit && std::fabs(hi) < kLimit;
}

}  // namespace

// The sizes below are computed with alloc::CheckedSize: a volume too large for 64 bits gives
// alloc::kSizeOverflow, which the memory plan reports as an overflow, never a wrapped size.
std::size_t GlobalMap::CellCount(const GlobalMapOptions& o) noexcept {
  alloc::CheckedSize cells = 1;
  for (int a = 0; a < 3; ++a) {
    double lo = 0, hi = 0;
    if (!AxisKeys(o.volume_min_m[a], o.volume_max_m[a], o.resolution_m, lo, hi)) {
      return alloc::kSizeOverflow;
    }
    cells *= alloc::CheckedSize::FromDouble(std::max(1.0, hi - lo));
  }
  return cells.value();
}

std::size_t GlobalMap::RequiredBytes(const GlobalMapOptions& o) noexcept {
  return (alloc::CheckedSize(CellCount(o)) * (sizeof(Cell) + sizeof(std::uint32_t)) +
          alloc::CheckedSize(o.max_submaps) * sizeof(Fused) + 3 * 64)
      .value();
}

std::size_t GlobalMap::OctreeBoundNodes(const GlobalMapOptions& o) noexcept {
  // The mirror's leaves have OctoMap keys floor(c / res) + 32768 over the volume; a node s
  // levels above the leaves holds keys k >> s, so per level the nodes are at most the product
  // over the axes of the distinct k >> s (exact when every voxel is known and none pruned).
  constexpr long kOffset = 32768;
  std::array<long, 3> lo{}, hi{};
  for (int a = 0; a < 3; ++a) {
    double lo_key = 0, hi_key = 0;
    if (!AxisKeys(o.volume_min_m[a], o.volume_max_m[a], o.resolution_m, lo_key, hi_key)) {
      return alloc::kSizeOverflow;
    }
    const auto k = static_cast<std::size_t>(a);
    lo[k] = static_cast<long>(lo_key) + kOffset;
    hi[k] = std::max(lo[k] + 1, static_cast<long>(hi_key) + kOffset) - 1;
  }
  alloc::CheckedSize nodes;
  for (int s = 0; s <= 16; ++s) {
    alloc::CheckedSize level = 1;
    for (std::size_t k = 0; k < 3; ++k) {
      level *= static_cast<std::size_t>((hi[k] >> s) - (lo[k] >> s) + 1);
    }
    nodes += level;
  }
  return nodes.value();
}

std::size_t GlobalMap::OctreeBoundBytes(const GlobalMapOptions& o) noexcept {
  const std::size_t leaves = CellCount(o);
  if (leaves == alloc::kSizeOverflow) return alloc::kSizeOverflow;
  return internal::OctreeHeapBytes(OctreeBoundNodes(o), leaves);
}

std::size_t GlobalMap::FixedHeapBytes() noexcept {
  using internal::MallocBytes;
  return MallocBytes(sizeof(internal::OctomapSpace)) + internal::TreeFixedBytes() +
         MallocBytes(internal::kOctomapKeyRayKeys * sizeof(octomap::OcTreeKey));
}

GlobalMap::GlobalMap() : octomap_(std::make_unique<internal::OctomapSpace>()) {}

GlobalMap::~GlobalMap() = default;

Status GlobalMap::Init(alloc::Arena& arena, const GlobalMapOptions& o) {
  if (!(o.resolution_m > 0) || !(o.volume_min_m.array() < o.volume_max_m.array()).all()) {
    return Status::Error(ErrorCode::kInvalidArgument, "global map: empty volume or bad resolution");
  }
  options_ = o;
  octomap_->key_space.setResolution(o.resolution_m);
  inverse_resolution_ = 1.0 / o.resolution_m;  // OctoMap's resolution_factor
  for (int a = 0; a < 3; ++a) {
    origin_key_[a] = static_cast<int>(std::floor(o.volume_min_m[a] / o.resolution_m));
    dims_[a] = static_cast<int>(std::ceil(o.volume_max_m[a] / o.resolution_m)) - origin_key_[a];
  }
  // OctoMap's key of world voxel 0 is coordToKey(0.0) (its voxel [0, res)).
  grid_offset_ = origin_key_ + Eigen::Vector3i::Constant(octomap_->key_space.coordToKey(0.0));
  const std::size_t n = static_cast<std::size_t>(dims_.x()) * static_cast<std::size_t>(dims_.y()) *
                        static_cast<std::size_t>(dims_.z());
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(cells_, n));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(stamps_, n));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(fused_, o.max_submaps));
  for (Cell& c : cells_) c = Cell{};
  for (std::uint32_t& t : stamps_) t = 0;
  stamp_ = 0;
  for (Fused& f : fused_) f = Fused{};
  counts_ = {};
  counts_.voxels = n;
  stats_ = {};
  dirty_ = true;
  octree_.reset();
  octree_bytes_ = 0;
  octree_high_water_ = 0;
  return Status::Ok();
}

bool GlobalMap::Index(const Eigen::Vector3d& p, std::size_t& index) const noexcept {
  Eigen::Vector3i c;
  for (int a = 0; a < 3; ++a) {
    const double k = std::floor(inverse_resolution_ * p[a]) - origin_key_[a];
    if (!(k >= 0 && k < dims_[a])) return false;
    c[a] = static_cast<int>(k);
  }
  index = CellIndex(c.x(), c.y(), c.z());
  return true;
}

Eigen::Vector3d GlobalMap::Center(std::size_t index) const noexcept {
  const auto nx = static_cast<std::size_t>(dims_.x()), ny = static_cast<std::size_t>(dims_.y());
  const Eigen::Vector3i c(static_cast<int>(index % nx), static_cast<int>((index / nx) % ny),
                          static_cast<int>(index / (nx * ny)));
  return ((c + origin_key_).cast<double>().array() + 0.5) * options_.resolution_m;
}

void GlobalMap::CountCell(const Cell& c, int delta) noexcept {
  if (!Known(c)) return;
  const auto d = static_cast<std::uint64_t>(static_cast<std::int64_t>(delta));
  counts_.known += d;
  if (c.log_odds >= 0)
    counts_.occupied += d;  // OctoMap's rule: occupied when ≥ threshold 0.5
  else
    counts_.free += d;
}

void GlobalMap::NextStamp() noexcept {
  if (++stamp_ != 0) return;
  for (std::uint32_t& t : stamps_) t = 0;  // after 2^32 observations: start the stamps again
  stamp_ = 1;
}

void GlobalMap::TouchPoint(const octomap::point3d& p, float log_odds, int sign) noexcept {
  octomap::OcTreeKey k;
  if (!octomap_->key_space.coordToKeyChecked(p, k)) {
    if (sign > 0) ++stats_.out_of_volume;
    return;
  }
  TouchKey(k, log_odds, sign);
}

void GlobalMap::TouchKey(const octomap::OcTreeKey& k, float log_odds, int sign) noexcept {
  const int x = k[0] - grid_offset_.x(), y = k[1] - grid_offset_.y(), z = k[2] - grid_offset_.z();
  if (static_cast<unsigned>(x) >= static_cast<unsigned>(dims_.x()) ||
      static_cast<unsigned>(y) >= static_cast<unsigned>(dims_.y()) ||
      static_cast<unsigned>(z) >= static_cast<unsigned>(dims_.z())) {
    if (sign > 0) ++stats_.out_of_volume;
    return;
  }
  TouchIndex(CellIndex(x, y, z), log_odds, sign);
}

inline void GlobalMap::TouchIndex(std::size_t index, float log_odds, int sign) noexcept {
  if (stamps_[index] == stamp_) return;  // an observation counts once per voxel
  stamps_[index] = stamp_;
  Cell& cell = cells_[index];
  CountCell(cell, -1);
  cell.log_odds += sign * static_cast<double>(log_odds);
  cell.observations += sign;
  CountCell(cell, +1);
  if (sign > 0) ++stats_.voxels_added;
}

// A scan as OctoMap inserts one (OccupancyOcTreeBase::computeUpdate): each return's voxel is
// hit, the voxels from the sonar to it (OctoMap's own computeRayKeys, so the very voxels an
// OctoMap would update, coordinates in float as OctoMap keeps them) are missed, a beam with no
// return misses up to max range including its last voxel, and a voxel both hit and crossed in
// the scan counts as hit (the hits go first; each voxel is touched once per scan).
void GlobalMap::ApplyScan(const SubmapMap& map, const Observation& o, const geometry::Pose3& pose,
                          int sign) {
  const Eigen::Matrix3d R = pose.R * o.pose.R;
  const Eigen::Vector3d origin = pose.Transform(o.pose.t);
  const octomap::point3d from = ToOctomap(origin);
  const std::span<const float> ranges = map.Ranges(o);
  std::array<octomap::point3d, hal::kMaxBeams> ends;
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const bool hit = ranges[i] != hal::SonarScan::kNoReturn;
    const double r = hit ? static_cast<double>(ranges[i]) : o.fan.max_range_m;
    ends[i] = ToOctomap(origin + r * (R * hal::BeamDirection(o.fan, static_cast<int>(i))));
    if (hit) TouchPoint(ends[i], kHitLogOdds, sign);
  }
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    if (!octomap_->key_space.computeRayKeys(from, ends[i],
                                            octomap_->ray)) {  // beyond OctoMap's key range
      if (sign > 0) ++stats_.out_of_volume;
      continue;
    }
    if (sign > 0) stats_.ray_voxels += octomap_->ray.size();
    for (const octomap::OcTreeKey& k : octomap_->ray) TouchKey(k, kMissLogOdds, sign);
    if (ranges[i] == hal::SonarScan::kNoReturn) TouchPoint(ends[i], kMissLogOdds, sign);
  }
}

void GlobalMap::Apply(const SubmapMap& map, std::size_t from, std::size_t to,
                      const geometry::Pose3& pose, int sign) {
  const std::span<const Observation> observations = map.Observations();
  for (std::size_t n = from; n < to; ++n) {
    const Observation& o = observations[n];
    NextStamp();
    switch (o.kind) {
      case Observation::Kind::kScan:
        ApplyScan(map, o, pose, sign);
        break;
      case Observation::Kind::kVehicle: {
        // The world-axis-aligned bound of the box at its world pose, clipped to the volume.
        const Eigen::Matrix3d R = pose.R * o.pose.R;
        const Eigen::Vector3d centre = pose.Transform(o.pose.t);
        const Eigen::Vector3d half = R.cwiseAbs() * (0.5 * o.size_m);
        const Eigen::Vector3i lo = Key(centre - half) - origin_key_,
                              hi = Key(centre + half) - origin_key_;
        const Eigen::Vector3i in_lo = lo.cwiseMax(0),
                              in_hi = hi.cwiseMin(dims_ - Eigen::Vector3i::Ones());
        const std::uint64_t all = static_cast<std::uint64_t>(
            (hi - lo + Eigen::Vector3i::Ones()).cast<std::int64_t>().prod());
        std::uint64_t inside = 0;
        if ((in_lo.array() <= in_hi.array()).all()) {
          inside = static_cast<std::uint64_t>(
              (in_hi - in_lo + Eigen::Vector3i::Ones()).cast<std::int64_t>().prod());
          for (int z = in_lo.z(); z <= in_hi.z(); ++z)
            for (int y = in_lo.y(); y <= in_hi.y(); ++y)
              for (int x = in_lo.x(); x <= in_hi.x(); ++x)
                TouchIndex(CellIndex(x, y, z), kMissLogOdds, sign);
        }
        if (sign > 0) stats_.out_of_volume += all - inside;
        break;
      }
      case Observation::Kind::kVoxel:
        TouchPoint(ToOctomap(pose.Transform(o.pose.t)), o.hit ? kHitLogOdds : kMissLogOdds, sign);
        break;
    }
  }
  dirty_ = true;
}

bool GlobalMap::Fuse(std::uint32_t id, const SubmapMap& map, const geometry::Pose3& pose,
                     double tol_m, double tol_rad) {
  GLOSSY_ASSERT(id < fused_.size(), "submap id %u beyond the global map's %zu", id, fused_.size());
  Fused& f = fused_[id];
  const std::size_t n = map.Observations().size();
  if (!f.fused) {
    Apply(map, 0, n, pose, +1);
    ++stats_.submaps_fused;
    f.fused = true;
    f.map = &map;
    f.pose = pose;
    f.observations = n;
    f.generation = map.Generation();
    return n > 0;
  }
  GLOSSY_ASSERT(f.map == &map && map.Generation() == f.generation && n >= f.observations,
                "submap %u is not the map it was fused with, or was cleared since", id);
  if (Moved(f.pose, pose, tol_m, tol_rad)) {
    Apply(map, 0, f.observations, f.pose, -1);
    Apply(map, 0, n, pose, +1);
    ++stats_.refusions;
    f.pose = pose;
    f.observations = n;
    return true;
  }
  if (n == f.observations) return false;
  Apply(map, f.observations, n, f.pose, +1);  // new observations, at the pose it is fused at
  f.observations = n;
  return true;
}

std::size_t GlobalMap::FuseAll(std::span<const SubmapAt> batch, double tol_m, double tol_rad) {
  ++batch_mark_;
  std::size_t moved = 0;
  for (const SubmapAt& s : batch) {
    GLOSSY_ASSERT(s.id < fused_.size() && s.map != nullptr,
                  "submap id %u beyond the global map's %zu", s.id, fused_.size());
    Fused& f = fused_[s.id];
    GLOSSY_ASSERT(f.batch_mark != batch_mark_, "submap %u twice in one batch", s.id);
    f.batch_mark = batch_mark_;
    moved += f.fused && Moved(f.pose, s.pose, tol_m, tol_rad) ? 1 : 0;
  }
  std::size_t changed = 0;
  if (2 * moved <= stats_.submaps_fused) {
    for (const SubmapAt& s : batch) changed += Fuse(s.id, *s.map, s.pose, tol_m, tol_rad) ? 1 : 0;
    return changed;
  }
  // Rebuild: the grid emptied, then every fused submap added once at its pose (the batch's new
  // one where it moved), then the batch's new submaps.
  for (const SubmapAt& s : batch) {
    Fused& f = fused_[s.id];
    if (!f.fused) continue;
    GLOSSY_ASSERT(f.map == s.map && s.map->Observations().size() >= f.observations,
                  "submap %u is not the map it was fused with", s.id);
    if (Moved(f.pose, s.pose, tol_m, tol_rad)) {
      f.pose = s.pose;
      ++stats_.refusions;
      ++changed;
    } else if (s.map->Observations().size() > f.observations) {
      ++changed;
    }
    f.observations = s.map->Observations().size();
  }
  for (Cell& c : cells_) c = Cell{};
  const std::uint64_t voxels = counts_.voxels;
  counts_ = {};
  counts_.voxels = voxels;
  for (std::uint32_t id = 0; id < fused_.size(); ++id) {
    const Fused& f = fused_[id];
    if (!f.fused) continue;
    GLOSSY_ASSERT(f.map->Generation() == f.generation, "submap %u was cleared since it was fused",
                  id);
    Apply(*f.map, 0, f.observations, f.pose, +1);
  }
  for (const SubmapAt& s : batch) {
    if (!fused_[s.id].fused) changed += Fuse(s.id, *s.map, s.pose) ? 1 : 0;
  }
  ++stats_.rebuilds;
  dirty_ = true;
  return changed;
}

void GlobalMap::Remove(std::uint32_t id, const SubmapMap& map) {
  GLOSSY_ASSERT(id < fused_.size(), "submap id %u beyond the global map's %zu", id, fused_.size());
  Fused& f = fused_[id];
  if (!f.fused) return;
  GLOSSY_ASSERT(f.map == &map && map.Generation() == f.generation,
                "submap %u is not the map it was fused with, or was cleared since", id);
  Apply(map, 0, f.observations, f.pose, -1);
  f = Fused{};
  --stats_.submaps_fused;
}

bool GlobalMap::InInitialFreeSpace(const Eigen::Vector3d& p) const noexcept {
  return !initial_free_released_ && ((p - options_.initial_free_center_m).cwiseAbs().array() <=
                                     0.5 * options_.initial_free_size_m.array())
                                        .all();
}

Occupancy GlobalMap::Observed(std::size_t index) const noexcept {
  const Cell& c = cells_[index];
  if (!Known(c)) return Occupancy::kUnknown;
  return c.log_odds >= 0 ? Occupancy::kOccupied : Occupancy::kFree;
}

Occupancy GlobalMap::State(const Eigen::Vector3d& p) const noexcept {
  std::size_t index = 0;
  if (!Index(p, index)) return Occupancy::kUnknown;
  const Occupancy o = Observed(index);
  if (o == Occupancy::kUnknown && InInitialFreeSpace(Center(index))) return Occupancy::kFree;
  return o;
}

bool GlobalMap::CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                        double max_range_m, Eigen::Vector3d* hit) const noexcept {
  bool found = false;
  Traverse(origin, dir, max_range_m, [&](std::size_t index) {
    if (Observed(index) != Occupancy::kOccupied) return true;
    found = true;
    if (hit != nullptr) *hit = Center(index);
    return false;
  });
  return found;
}

std::shared_ptr<const octomap::OcTree> GlobalMap::Octree() {
  if (!dirty_ && octree_ != nullptr) return octree_;
  auto tree = std::make_shared<octomap::OcTree>(options_.resolution_m);
  // The mirror's clamping is widened to ±27.6 log-odds (OctoMap clamps whatever it is given), so
  // its values are the grid's sums up to there and its occupancy (the sign) is the grid's.
  tree->setClampingThresMin(1e-12);
  tree->setClampingThresMax(1.0 - 1e-12);
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    if (!Known(cells_[i])) continue;
    tree->setNodeValue(ToOctomap(Center(i)), static_cast<float>(cells_[i].log_odds), true);
  }
  tree->updateInnerOccupancy();
  octree_bytes_ = internal::OctreeHeapBytes(tree->size(), tree->getNumLeafNodes());
  octree_high_water_ = std::max(octree_high_water_, octree_bytes_);
  octree_ = std::move(tree);
  dirty_ = false;
  return octree_;
}

std::size_t GlobalMap::OctreeNodes() const noexcept { return octree_ ? octree_->size() : 0; }

Status GlobalMap::WriteBt(const std::string& path) {
  const auto tree = Octree();
  if (!tree->writeBinaryConst(path)) {
    return Status::Error(ErrorCode::kIoError, "%s: cannot write the OctoMap", path.c_str());
  }
  return Status::Ok();
}

Status GlobalMap::WriteOccupiedPly(const std::string& path) const {
  std::ofstream out(path);
  if (!out) return Status::Error(ErrorCode::kIoError, "%s: cannot create", path.c_str());
  out << "ply\nformat ascii 1.0\nelement vertex " << counts_.occupied
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  char line[96];
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    if (Observed(i) != Occupancy::kOccupied) continue;
    const Eigen::Vector3d c = Center(i);
    std::snprintf(line, sizeof(line), "%.4f %.4f %.4f\n", c.x(), c.y(), c.z());
    out << line;
  }
  out.flush();
  if (!out) return Status::Error(ErrorCode::kIoError, "%s: write failed", path.c_str());
  return Status::Ok();
}

}  // namespace glossy::mapping
