// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <array>
#include <span>

#include "alloc/fixed_vector.hpp"
#include "features/kdtree.hpp"
#include "features/normals.hpp"

namespace glossy::features {

/// SHOT's local reference frame at a point (Tombari et al.; PCL's
/// SHOTLocalReferenceFrameEstimation).
struct LocalFrame {
  Eigen::Vector3f x = Eigen::Vector3f::Zero();
  Eigen::Vector3f y = Eigen::Vector3f::Zero();
  Eigen::Vector3f z = Eigen::Vector3f::Zero();
  bool valid = false;  ///< False with fewer than 5 neighbours (PCL writes NaN): never use it.
};

/// SHOT352: 32 spatial volumes × 11 cosine bins, L2-normalised.
inline constexpr std::size_t kShotSize = 352;
using ShotDescriptor = std::array<float, kShotSize>;

/// Scratch for one neighbourhood (indices and their squared distances), sized for the largest.
struct ShotScratch {
  alloc::FixedVector<std::uint32_t> indices;
  alloc::FixedVector<float> sq_dists;
  alloc::FixedVector<Eigen::Vector3d> offsets;  // frame: neighbour offsets (centre excluded)
  alloc::FixedVector<float> offset_sq;          // and their squared distances
  alloc::FixedVector<std::uint32_t> order;      // distance order, only for the rare tie-break
  [[nodiscard]] Status Init(alloc::Arena& arena, std::size_t max_neighbours) {
    GLOSSY_RETURN_IF_ERROR(indices.Init(arena, max_neighbours));
    GLOSSY_RETURN_IF_ERROR(offsets.Init(arena, max_neighbours));
    GLOSSY_RETURN_IF_ERROR(offset_sq.Init(arena, max_neighbours));
    GLOSSY_RETURN_IF_ERROR(order.Init(arena, max_neighbours));
    return sq_dists.Init(arena, max_neighbours);
  }
  /// Arena bytes Init takes.
  static std::size_t RequiredBytes(std::size_t max_neighbours) {
    return max_neighbours *
               (2 * sizeof(std::uint32_t) + 2 * sizeof(float) + sizeof(Eigen::Vector3d)) +
           5 * 64;
  }
};

/// The frame at `centre` from the points of `surface` (the tree's cloud) within `radius`: the
/// eigenvectors of the distance-weighted covariance about the centre (weights radius − d), x
/// the largest and z the smallest, each oriented towards the majority of the neighbours (ties
/// broken by the 5 neighbours around the median distance), y = z × x.
LocalFrame ComputeShotFrame(const KdTree& surface, const Eigen::Vector3f& centre, float radius,
                            ShotScratch& scratch);

/// The SHOT352 descriptor at `centre` with frame `frame`, over the surface points within
/// `radius` and their normals (one per surface point). False (and `out` untouched) when the
/// frame is invalid, fewer than 5 points lie within the radius (PCL writes NaN there) or the
/// radius fails CheckRadius.
bool ComputeShot(const KdTree& surface, std::span<const Normal> surface_normals,
                 const Eigen::Vector3f& centre, const LocalFrame& frame, float radius,
                 ShotScratch& scratch, ShotDescriptor& out);

/// The frame and the descriptor at `centre` from one neighbourhood search (both with `radius`,
/// as PCL does by default); what glossy features and the submap pipeline use. False when either
/// is invalid (a radius CheckRadius refuses gives an invalid frame).
bool ComputeShotAndFrame(const KdTree& surface, std::span<const Normal> surface_normals,
                         const Eigen::Vector3f& centre, float radius, ShotScratch& scratch,
                         LocalFrame& frame, ShotDescriptor& out);

}  // namespace glossy::features
