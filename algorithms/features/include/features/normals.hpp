// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <span>

#include "alloc/fixed_vector.hpp"
#include "alloc/status.hpp"
#include "features/kdtree.hpp"

namespace glossy::features {

/// Largest neighbourhood radius (m) the features take: its square stays far inside float's range
/// (a radius of 1e20 squares to inf) and no submap is wider.
inline constexpr float kMaxRadius_m = 1e4f;

/// Ok when `radius_m` is finite, positive and at most kMaxRadius_m; else an error naming `what`
/// ("normal radius") and the value. Validate options with it before EstimateNormals, Harris and
/// SHOT, which take a bad radius as a programming error (normals, Harris) or an invalid result.
[[nodiscard]] Status CheckRadius(float radius_m, const char* what);

/// A surface normal with PCL's curvature λ₀ / (λ₀ + λ₁ + λ₂); invalid when the neighbourhood
/// had fewer than 3 points (PCL writes NaN there) or is coincident or collinear (no plane).
struct Normal {
  Eigen::Vector3f n = Eigen::Vector3f::Zero();
  float curvature = 0;
  bool valid = false;
};

/// The normal and curvature of a point set by PCA: the eigenvector of the smallest eigenvalue of
/// its covariance (accumulated in double precision), as PCL's computePointNormal.
Normal NormalOfPoints(std::span<const Eigen::Vector3f> points,
                      std::span<const std::uint32_t> indices);

/// PCL's NormalEstimation: for every point of the tree's cloud, PCA over all points within
/// `radius` (the point included; CheckRadius must accept it), the normal flipped to face
/// `viewpoint`. `scratch` holds one
/// neighbourhood (its capacity bounds the neighbours used; overflow is counted in it).
void EstimateNormals(const KdTree& tree, float radius, const Eigen::Vector3f& viewpoint,
                     alloc::FixedVector<std::uint32_t>& scratch, std::span<Normal> out);

}  // namespace glossy::features
