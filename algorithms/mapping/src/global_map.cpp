// SPDX-License-Identifier: MIT
// Exactness of re-fusion: a voxel's log-odds is a sum of OctoMap's two float increments (hit
// +0.847, miss −0.405), one per observation that touched it, summed in double. With fewer than
// 2^28 terms the sums need fewer than double's 53 significant bits, so they are exact and
// independent of order, and taking a submap's contribution out (the same traversal with the
// sign turned) restores the previous sum bit for bit: the re-fusion test checks equality with a
// fusion from scratch, and a voxel whose observations are all taken out is unknown again.
#include "mapping/global_map.hpp"

#include <array>
#include <cstdio>
#include <fstream>
#include <cstddef>
#include <limits>

#include "submap/submap_builder.hpp"

namespace glossy::mapping {
namespace {

octomap::point3d ToPoint(const Eigen::Vector3d& v) {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

bool Moved(const geometry::Pose3& a, const geometry::Pose3& b, double tol_m, double tol_rad) {
  const double dt = (a.t - b.t).norm();
  const double dr = geometry::LogSO3(a.R.transpose() * b.R).norm();
  return dt > tol_m || dr > tol_rad;
}

}  // namespace

std::size_t GlobalMap::CellCount(const GlobalMapOptions& o) noexcept {
  std::size_t cells = 1;
  for (int a = 0; a < 3; ++a) {
    const auto lo = static_cast<long>(std::floor(o.volume_min_m[a] / o.resolution_m));
    const auto hi = static_cast<long>(std::ceil(o.volume_max_m[a] / o.resolution_m));
    cells *= static_cast<std::size_t>(std::max(1L, hi - lo));
  }
  return cells;
}

std::size_t GlobalMap::RequiredBytes(const GlobalMapOptions& o) noexcept {
  return CellCount(o) * (sizeof(Cell) + sizeof(std::uint32_t)) + o.max_submaps * sizeof(Fused) + 3 * 64;
}

Status GlobalMap::Init(alloc::Arena& arena, const GlobalMapOptions& o) {
  if (!(o.resolution_m > 0) || !(o.volume_min_m.array() < o.volume_max_m.array()).all()) {
    return Status::Error(ErrorCode::kInvalidArgument, "global map: empty volume or bad resolution");
  }
  options_ = o;
  for (int a = 0; a < 3; ++a) {
    origin_key_[a] = static_cast<int>(std::floor(o.volume_min_m[a] / o.resolution_m));
    dims_[a] = static_cast<int>(std::ceil(o.volume_max_m[a] / o.resolution_m)) - origin_key_[a];
  }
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
  return Status::Ok();
}

bool GlobalMap::Index(const Eigen::Vector3d& p, std::size_t& index) const noexcept {
  Eigen::Vector3i c;
  for (int a = 0; a < 3; ++a) {
    const double k = std::floor(p[a] / options_.resolution_m) - origin_key_[a];
    if (!(k >= 0 && k < dims_[a])) return false;
    c[a] = static_cast<int>(k);
  }
  index = (static_cast<std::size_t>(c.z()) * static_cast<std::size_t>(dims_.y()) +
           static_cast<std::size_t>(c.y())) * static_cast<std::size_t>(dims_.x()) +
          static_cast<std::size_t>(c.x());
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
  if (c.log_odds >= 0) counts_.occupied += d;  // OctoMap's rule: occupied when ≥ threshold 0.5
  else counts_.free += d;
}

void GlobalMap::NextStamp() noexcept {
  if (++stamp_ != 0) return;
  for (std::uint32_t& t : stamps_) t = 0;  // after 2^32 observations: start the stamps again
  stamp_ = 1;
}

void GlobalMap::Touch(const Eigen::Vector3i& key, float log_odds, int sign) noexcept {
  const Eigen::Vector3i c = key - origin_key_;
  if ((c.array() < 0).any() || (c.array() >= dims_.array()).any()) {
    if (sign > 0) ++stats_.out_of_volume;
    return;
  }
  TouchIndex((static_cast<std::size_t>(c.z()) * static_cast<std::size_t>(dims_.y()) +
              static_cast<std::size_t>(c.y())) * static_cast<std::size_t>(dims_.x()) +
                 static_cast<std::size_t>(c.x()),
             log_odds, sign);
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

namespace {

// The axis whose voxel boundary the ray meets first; ties broken as OctoMap's computeRayKeys.
inline int NearestAxis(const double (&t_max)[3]) noexcept {
  if (t_max[0] < t_max[1]) return t_max[0] < t_max[2] ? 0 : 2;
  return t_max[1] < t_max[2] ? 1 : 2;
}

}  // namespace

// The voxels a segment crosses from `from`'s voxel up to, not including, `to`'s, each missed:
// the 3D DDA of OctoMap's computeRayKeys, on linear grid indices. Each step moves one axis
// towards the end, so the end's voxel is reached after as many steps as the keys differ by
// (Manhattan); a segment that leaves the volume (convex) does not come back, and the voxels it
// would still cross are counted as rejected. A segment that starts outside takes the checked
// path (Touch per voxel).
void GlobalMap::MissAlong(const Eigen::Vector3d& from, const Eigen::Vector3d& to, int sign) noexcept {
  const double res = options_.resolution_m;
  const Eigen::Vector3i key = Key(from), end = Key(to);
  int steps = (end - key).cwiseAbs().sum();
  if (steps == 0) return;
  Eigen::Vector3d dir = to - from;
  dir /= dir.norm();
  const std::ptrdiff_t stride[3] = {1, dims_.x(), static_cast<std::ptrdiff_t>(dims_.x()) * dims_.y()};
  int c[3], step[3];
  double t_max[3], t_delta[3];
  std::ptrdiff_t index = 0, index_step[3];
  bool inside = true;
  for (int a = 0; a < 3; ++a) {
    c[a] = key[a] - origin_key_[a];
    inside = inside && c[a] >= 0 && c[a] < dims_[a];
    index += c[a] * stride[a];
    if (dir[a] == 0) {
      step[a] = 0;
      t_max[a] = t_delta[a] = std::numeric_limits<double>::max();
    } else {
      step[a] = dir[a] > 0 ? 1 : -1;
      t_max[a] = ((key[a] + (step[a] > 0 ? 1 : 0)) * res - from[a]) / dir[a];
      t_delta[a] = res / std::abs(dir[a]);
    }
    index_step[a] = step[a] * stride[a];
  }
  if (!inside) {  // the checked path
    Eigen::Vector3i k = key;
    for (; steps > 0; --steps) {
      Touch(k, kMissLogOdds, sign);
      const int a = NearestAxis(t_max);
      k[a] += step[a];
      t_max[a] += t_delta[a];
    }
    return;
  }
  for (; steps > 0; --steps) {
    TouchIndex(static_cast<std::size_t>(index), kMissLogOdds, sign);
    const int a = NearestAxis(t_max);
    c[a] += step[a];
    index += index_step[a];
    t_max[a] += t_delta[a];
    if (static_cast<unsigned>(c[a]) >= static_cast<unsigned>(dims_[a])) {  // left the volume
      if (sign > 0) stats_.out_of_volume += static_cast<std::uint64_t>(steps - 1);
      return;
    }
  }
}

// A scan as OctoMap inserts one: each return's voxel is hit, the voxels from the sonar to it
// are missed, a beam with no return misses up to max range including its last voxel, and a
// voxel both hit and crossed in the scan counts as hit (the hits go first; each voxel is
// touched once per scan).
void GlobalMap::ApplyScan(const SubmapMap& map, const Observation& o, const geometry::Pose3& pose,
                          int sign) {
  const Eigen::Matrix3d R = pose.R * o.pose.R;
  // Ray ends in float, as OctoMap keeps coordinates: a point on a voxel boundary falls on the
  // side it does in an OctoMap.
  const Eigen::Vector3d origin = pose.Transform(o.pose.t).cast<float>().cast<double>();
  const std::span<const float> ranges = map.Ranges(o);
  std::array<Eigen::Vector3d, hal::kMaxBeams> ends;
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const bool hit = ranges[i] != hal::SonarScan::kNoReturn;
    const double r = hit ? static_cast<double>(ranges[i]) : o.fan.max_range_m;
    ends[i] = (origin + r * (R * submap::BeamDirection(o.fan, static_cast<int>(i)))).cast<float>().cast<double>();
    if (hit) Touch(Key(ends[i]), kHitLogOdds, sign);
  }
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    MissAlong(origin, ends[i], sign);
    if (ranges[i] == hal::SonarScan::kNoReturn) Touch(Key(ends[i]), kMissLogOdds, sign);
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
        // The world-axis-aligned bound of the box at its world pose.
        const Eigen::Matrix3d R = pose.R * o.pose.R;
        const Eigen::Vector3d centre = pose.Transform(o.pose.t);
        const Eigen::Vector3d half = R.cwiseAbs() * (0.5 * o.size_m);
        const Eigen::Vector3i lo = Key(centre - half), hi = Key(centre + half);
        for (int z = lo.z(); z <= hi.z(); ++z)
          for (int y = lo.y(); y <= hi.y(); ++y)
            for (int x = lo.x(); x <= hi.x(); ++x) Touch({x, y, z}, kMissLogOdds, sign);
        break;
      }
      case Observation::Kind::kVoxel:
        Touch(Key(pose.Transform(o.pose.t)), o.hit ? kHitLogOdds : kMissLogOdds, sign);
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
    f = Fused{true, &map, pose, n, map.Generation()};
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

bool GlobalMap::MovedFrom(const Fused& f, const geometry::Pose3& pose, double tol_m,
                          double tol_rad) const noexcept {
  return f.fused && Moved(f.pose, pose, tol_m, tol_rad);
}

std::size_t GlobalMap::FuseAll(std::span<const SubmapAt> batch, double tol_m, double tol_rad) {
  std::size_t moved = 0;
  for (const SubmapAt& s : batch) {
    GLOSSY_ASSERT(s.id < fused_.size() && s.map != nullptr, "submap id %u beyond the global map's %zu",
                  s.id, fused_.size());
    moved += MovedFrom(fused_[s.id], s.pose, tol_m, tol_rad) ? 1 : 0;
  }
  std::size_t changed = 0;
  if (2 * moved <= stats_.submaps_fused) {
    for (const SubmapAt& s : batch) changed += Fuse(s.id, *s.map, s.pose, tol_m, tol_rad) ? 1 : 0;
    return changed;
  }
  // Rebuild: the grid emptied, then every fused submap added once at its pose (the batch's new
  // one where it moved), then the batch's new submaps.
  for (Cell& c : cells_) c = Cell{};
  const std::uint64_t voxels = counts_.voxels;
  counts_ = {};
  counts_.voxels = voxels;
  for (const SubmapAt& s : batch) {
    Fused& f = fused_[s.id];
    if (!f.fused) continue;
    GLOSSY_ASSERT(f.map == s.map && s.map->Generation() == f.generation &&
                      s.map->Observations().size() >= f.observations,
                  "submap %u is not the map it was fused with, or was cleared since", s.id);
    if (Moved(f.pose, s.pose, tol_m, tol_rad)) {
      f.pose = s.pose;
      ++stats_.refusions;
      ++changed;
    } else if (s.map->Observations().size() > f.observations) {
      ++changed;
    }
    f.observations = s.map->Observations().size();
  }
  for (Fused& f : fused_) {
    if (f.fused) Apply(*f.map, 0, f.observations, f.pose, +1);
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
  GLOSSY_ASSERT(map.Generation() == f.generation, "submap %u was cleared since it was fused", id);
  Apply(map, 0, f.observations, f.pose, -1);
  f = Fused{};
  --stats_.submaps_fused;
}

bool GlobalMap::InInitialFreeSpace(const Eigen::Vector3d& p) const noexcept {
  return ((p - options_.initial_free_center_m).cwiseAbs().array() <=
          0.5 * options_.initial_free_size_m.array()).all();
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
  // The mirror keeps the sums as they are (no clamping), so its occupancy equals the grid's.
  tree->setClampingThresMin(1e-12);
  tree->setClampingThresMax(1.0 - 1e-12);
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    if (!Known(cells_[i])) continue;
    tree->setNodeValue(ToPoint(Center(i)), static_cast<float>(cells_[i].log_odds), true);
  }
  tree->updateInnerOccupancy();
  octree_ = std::move(tree);
  dirty_ = false;
  return octree_;
}

std::size_t GlobalMap::OctreeNodes() const noexcept { return octree_ ? octree_->size() : 0; }
std::size_t GlobalMap::OctreeBytes() const noexcept { return octree_ ? octree_->memoryUsage() : 0; }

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
