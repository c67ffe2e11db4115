// SPDX-License-Identifier: MIT
// Exactness of re-fusion: contributions are OctoMap's float log-odds (sums of hit/miss
// increments, within the submap maps' clamping range of ±13.8) times overlap weights quantised
// to 1/32 per axis, summed in double. Their significant bits relative to the
// largest stay far below double's 53, so the sums are exact and independent of order, and taking
// a contribution out restores the previous sum bit for bit (the re-fusion test checks equality
// with a fusion from scratch): a cell whose contributions are all taken out is back to zero
// weight, unknown.
#include "mapping/global_map.hpp"

#include <cstdio>
#include <fstream>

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
  return CellCount(o) * sizeof(Cell) + o.max_submaps * sizeof(Fused) + 2 * 64;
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
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(fused_, o.max_submaps));
  for (Cell& c : cells_) c = Cell{};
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

// Each local voxel spreads its log-odds over the world voxels its transformed box overlaps,
// weighted by the overlap (per axis, the rotated voxel taken as an axis-aligned cube of the
// same size), so a map shifted or rotated against the grid is resampled instead of snapped.
// Overlaps are quantised to 1/32 per axis, which keeps every product and sum exact in double.
void GlobalMap::Apply(const SubmapMap& map, const geometry::Pose3& pose, float sign) {
  const octomap::OcTree& tree = map.Tree();
  const double res = options_.resolution_m;
  const double local_res = tree.getResolution();
  GLOSSY_ASSERT(local_res <= 2.0 * res, "submap voxels (%g m) coarser than twice the global (%g m)",
                local_res, res);
  const unsigned max_depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const double lo = static_cast<double>(it->getLogOdds());
    const int per_axis = 1 << (max_depth - it.getDepth());  // a pruned leaf covers per_axis³ voxels
    const octomap::point3d c = it.getCoordinate();
    const Eigen::Vector3d corner =
        Eigen::Vector3d(c.x(), c.y(), c.z()) - Eigen::Vector3d::Constant(0.5 * local_res * per_axis);
    for (int i = 0; i < per_axis; ++i)
      for (int j = 0; j < per_axis; ++j)
        for (int k = 0; k < per_axis; ++k) {
          const Eigen::Vector3d local = corner + local_res * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
          const Eigen::Vector3d world = pose.Transform(local);
          // The local cube [world ± local_res/2] overlaps up to 3 world cells per axis; each
          // overlap is a fraction of a world voxel, quantised to 1/32.
          int first[3], cells[3];
          double share[3][3];
          for (int a = 0; a < 3; ++a) {
            const double lo_edge = (world[a] - 0.5 * local_res) / res;
            const double hi_edge = (world[a] + 0.5 * local_res) / res;
            first[a] = static_cast<int>(std::floor(lo_edge));
            cells[a] = 0;
            for (int n = 0; n < 3; ++n) {
              const double from = std::max(lo_edge, static_cast<double>(first[a] + n));
              const double to = std::min(hi_edge, static_cast<double>(first[a] + n + 1));
              share[a][n] = to > from ? std::round((to - from) * 32.0) / 32.0 : 0.0;
              if (share[a][n] > 0) cells[a] = n + 1;
            }
          }
          for (int dz = 0; dz < cells[2]; ++dz)
            for (int dy = 0; dy < cells[1]; ++dy)
              for (int dx = 0; dx < cells[0]; ++dx) {
                const double w = share[0][dx] * share[1][dy] * share[2][dz];
                if (w == 0) continue;
                const Eigen::Vector3d centre =
                    (Eigen::Vector3d(first[0] + dx, first[1] + dy, first[2] + dz).array() + 0.5) * res;
                std::size_t index = 0;
                if (!Index(centre, index)) {
                  if (sign > 0) ++stats_.out_of_volume;
                  continue;
                }
                Cell& cell = cells_[index];
                CountCell(cell, -1);
                if (sign > 0) {
                  cell.log_odds += w * lo;
                  cell.weight += w;
                  ++stats_.voxels_added;
                } else {
                  cell.log_odds -= w * lo;
                  cell.weight -= w;
                }
                CountCell(cell, +1);
              }
        }
  }
  dirty_ = true;
}

bool GlobalMap::Fuse(std::uint32_t id, const SubmapMap& map, const geometry::Pose3& pose,
                     double tol_m, double tol_rad) {
  GLOSSY_ASSERT(id < fused_.size(), "submap id %u beyond the global map's %zu", id, fused_.size());
  Fused& f = fused_[id];
  if (f.fused) {
    GLOSSY_ASSERT(map.Scans() == f.scans, "submap %u changed (%u scans, fused with %u) since it was fused",
                  id, map.Scans(), f.scans);
    if (!Moved(f.pose, pose, tol_m, tol_rad)) return false;
    Apply(map, f.pose, -1.0F);
    ++stats_.refusions;
  } else {
    ++stats_.submaps_fused;
  }
  Apply(map, pose, 1.0F);
  f.fused = true;
  f.pose = pose;
  f.scans = map.Scans();
  return true;
}

void GlobalMap::Remove(std::uint32_t id, const SubmapMap& map) {
  GLOSSY_ASSERT(id < fused_.size(), "submap id %u beyond the global map's %zu", id, fused_.size());
  Fused& f = fused_[id];
  if (!f.fused) return;
  GLOSSY_ASSERT(map.Scans() == f.scans, "submap %u changed since it was fused", id);
  Apply(map, f.pose, -1.0F);
  f.fused = false;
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
