// SPDX-License-Identifier: MIT
#include "features/normals.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace glossy::features {

Status CheckRadius(float radius_m, const char* what) {
  if (std::isfinite(radius_m) && radius_m > 0 && radius_m <= kMaxRadius_m) return Status::Ok();
  return Status::Error(ErrorCode::kInvalidArgument, "%s must be a number in (0, %g] m, not %g",
                       what, static_cast<double>(kMaxRadius_m), static_cast<double>(radius_m));
}

Normal NormalOfPoints(std::span<const Eigen::Vector3f> points,
                      std::span<const std::uint32_t> indices) {
  Normal out;
  if (indices.size() < 3) return out;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::uint32_t i : indices) mean += points[i].cast<double>();
  mean /= static_cast<double>(indices.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::uint32_t i : indices) {
    const Eigen::Vector3d d = points[i].cast<double>() - mean;
    cov.noalias() += d * d.transpose();
  }
  cov /= static_cast<double>(indices.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);
  const Eigen::Vector3d lambda = eig.eigenvalues();  // ascending
  const double sum = lambda.sum();
  out.n = eig.eigenvectors().col(0).normalized().cast<float>();
  out.curvature = sum > 0 ? static_cast<float>(lambda[0] / sum) : 0.0f;
  // Coincident or collinear neighbours leave the normal undefined (PCL returns an arbitrary
  // one there); such a normal is marked invalid so that nothing downstream trusts it.
  out.valid = out.n.allFinite() && sum > 0 && lambda[1] > 1e-12 * sum;
  return out;
}

void EstimateNormals(const KdTree& tree, float radius, const Eigen::Vector3f& viewpoint,
                     alloc::FixedVector<std::uint32_t>& scratch, std::span<Normal> out) {
  const auto points = tree.points();
  GLOSSY_ASSERT(out.size() >= points.size(), "normals: %zu outputs for %zu points", out.size(),
                points.size());
  GLOSSY_ASSERT(CheckRadius(radius, "normal radius").ok(), "normals: radius %g",
                static_cast<double>(radius));
  for (std::size_t i = 0; i < points.size(); ++i) {
    scratch.Clear();
    tree.RadiusSearch(points[i], radius, scratch);
    Normal n = NormalOfPoints(points, scratch.span());
    if (n.valid && (viewpoint - points[i]).dot(n.n) < 0) n.n = -n.n;
    out[i] = n;
  }
}

}  // namespace glossy::features
