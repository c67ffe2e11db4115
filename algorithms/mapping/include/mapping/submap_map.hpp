// SPDX-License-Identifier: MIT
// A submap's local map (ARCHITECTURE.md §4.8): the observations of the submap in its base frame
// (each sonar scan with its sensor origin, the vehicle's box at each scan, single voxel
// observations), kept in arena storage, and an OctoMap of them (resolution 0.15 m) filled by ray
// insertion. Adding an observation copies it and allocates nothing; the OctoMap is made and
// brought up to date from the observations only when it is asked for (tools and tests; OctoMap
// allocates its nodes and 1.2 MB of key-ray buffers itself, so a map nobody asks holds no heap).
// The global map re-casts the same observations in the world grid at the submap's pose, which
// is what makes its fusion equal a map built from every scan (docs/maps.md).
#pragma once

#include <octomap/OcTree.h>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "alloc/arena.hpp"
#include "alloc/assert.hpp"
#include "alloc/fixed_vector.hpp"
#include "alloc/resource_stats.hpp"
#include "alloc/status.hpp"
#include "geometry/se3.hpp"
#include "hal/messages.hpp"

namespace glossy::mapping {

/// Occupancy of a voxel.
enum class Occupancy : std::uint8_t { kUnknown = 0, kFree, kOccupied };

/// A point as OctoMap takes it (float coordinates).
inline octomap::point3d ToOctomap(const Eigen::Vector3d& v) noexcept {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

/// OctoMap's sensor model (probabilities 0.7 / 0.4) as the float log-odds OctoMap adds.
inline constexpr float kHitLogOdds = 0.84729786F;    // log(0.7 / 0.3)
inline constexpr float kMissLogOdds = -0.40546511F;  // log(0.4 / 0.6)

/// One observation of a submap, in its base frame.
struct Observation {
  enum class Kind : std::uint8_t { kScan, kVehicle, kVoxel };
  Kind kind = Kind::kScan;
  bool hit = false;         ///< kVoxel: observed occupied (else free).
  std::uint16_t beams = 0;  ///< kScan: beams, their ranges from `first_range`.
  std::uint32_t first_range = 0;
  geometry::Pose3 pose;  ///< kScan: the sonar; kVehicle: the vehicle; kVoxel: t = the point.
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  ///< kVehicle: the box.
  hal::SonarFan fan;                                 ///< kScan: the fan's geometry.
};

/// Storage a submap map needs: observations (a scan and a vehicle box per scan is two) and
/// beam ranges (beams per scan × scans).
struct SubmapMapCapacity {
  std::size_t observations = 0;
  std::size_t ranges = 0;
};

/// The local map of one submap.
class SubmapMap {
 public:
  /// Arena bytes Init needs (alloc::kSizeOverflow when they do not fit in 64 bits).
  static std::size_t RequiredBytes(const SubmapMapCapacity& c) noexcept;
  /// A map with voxels of `resolution_m` (Table III: 0.15 m); no storage until Init.
  explicit SubmapMap(double resolution_m) noexcept;
  SubmapMap(const SubmapMap&) = delete;
  SubmapMap& operator=(const SubmapMap&) = delete;
  ~SubmapMap();
  /// Takes storage for `c` from `arena`.
  [[nodiscard]] Status Init(alloc::Arena& arena, const SubmapMapCapacity& c);

  /// Records one scan taken with the sonar at `sonar_in_base` (sonar frame → base frame): every
  /// beam's voxels from the origin to the return are observed free and the return's voxel
  /// occupied; a beam with no return clears free space up to the fan's max range, no hit.
  /// Returns false (and counts a drop) when the storage is full.
  bool InsertScan(const hal::SonarScan& scan, const geometry::Pose3& sonar_in_base) noexcept;
  /// Records the vehicle's box (size_m, centred on and turned with `vehicle_in_base`): the
  /// voxels of its axis-aligned bound are observed free. The vehicle was there, so that water is
  /// free even where the sonar never looked (behind it); it is the region the collision checker
  /// asks about.
  bool InsertVehicle(const geometry::Pose3& vehicle_in_base,
                     const Eigen::Vector3d& size_m) noexcept;
  /// Records one observation of the voxel containing `p` (base frame): occupied or free.
  bool InsertVoxel(const Eigen::Vector3d& p, bool occupied) noexcept;
  /// Forgets every observation (the map can be reused; the global map must not hold it then).
  void Clear();

  /// The observations, in the order recorded.
  [[nodiscard]] std::span<const Observation> Observations() const noexcept {
    return observations_.span();
  }
  /// The ranges of scan observation `o`.
  [[nodiscard]] std::span<const float> Ranges(const Observation& o) const noexcept {
    return ranges_.span().subspan(o.first_range, o.beams);
  }
  /// Scans recorded.
  [[nodiscard]] std::uint32_t Scans() const noexcept { return scans_; }
  /// Observations refused because the storage was full.
  [[nodiscard]] std::uint64_t Dropped() const noexcept { return dropped_; }
  /// The observation storage: capacity, use, high-water, observations refused.
  [[nodiscard]] alloc::ResourceStats Stats() const noexcept {
    alloc::ResourceStats s = observations_.Stats();
    s.overflows = dropped_;
    return s;
  }
  /// Incremented by Clear: tells the global map that a map it fused was reused.
  [[nodiscard]] std::uint32_t Generation() const noexcept { return generation_; }
  [[nodiscard]] double Resolution() const noexcept { return resolution_m_; }

  /// The OctoMap of the observations (base frame), made on the first call and brought up to
  /// date (ray insertion of what was recorded since the last call); allocates, so not for the
  /// onboard path (the global map re-casts the observations itself).
  [[nodiscard]] const octomap::OcTree& Tree() const;
  /// Occupancy of the voxel containing `p` (base frame), from Tree().
  [[nodiscard]] Occupancy State(const Eigen::Vector3d& p) const;

 private:
  struct TreeCache;
  void InsertIntoTree(TreeCache& c, const Observation& o) const;

  double resolution_m_;
  alloc::FixedVector<Observation> observations_;
  alloc::FixedVector<float> ranges_;
  std::uint32_t scans_ = 0;
  std::uint64_t dropped_ = 0;
  std::uint32_t generation_ = 0;
  // The OctoMap is a cache of the observations, made by the first Tree() call.
  mutable std::unique_ptr<TreeCache> cache_;
};

/// A submap map with its own storage, taken from the heap at construction: for offline tools
/// and tests. Onboard code gives SubmapMap::Init its share of the memory plan instead.
class OwnedSubmapMap : public SubmapMap {
 public:
  OwnedSubmapMap(double resolution_m, const SubmapMapCapacity& c)
      : SubmapMap(resolution_m), memory_(RequiredBytes(c)), arena_(memory_) {
    const Status s = Init(arena_, c);
    GLOSSY_ASSERT(s.ok(), "submap map: %s", s.c_str());
  }

 private:
  std::vector<std::byte> memory_;
  alloc::Arena arena_;
};

}  // namespace glossy::mapping
