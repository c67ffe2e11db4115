// SPDX-License-Identifier: MIT
#include "features/harris.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace glossy::features {

Status Validate(const HarrisOptions& o) {
  GLOSSY_RETURN_IF_ERROR(CheckRadius(o.radius, "harris radius"));
  if (!std::isfinite(o.threshold)) {
    return Status::Error(ErrorCode::kInvalidArgument, "harris threshold must be finite, not %g",
                         static_cast<double>(o.threshold));
  }
  return Status::Ok();
}

void HarrisResponses(const KdTree& cloud, std::span<const Normal> normals, const HarrisOptions& o,
                     alloc::FixedVector<std::uint32_t>& scratch, std::span<float> responses) {
  const auto pts = cloud.points();
  GLOSSY_ASSERT(normals.size() == pts.size() && responses.size() >= pts.size(),
                "harris: %zu normals and %zu responses for %zu points", normals.size(),
                responses.size(), pts.size());
  GLOSSY_ASSERT(Validate(o).ok(), "harris: radius %g, threshold %g", static_cast<double>(o.radius),
                static_cast<double>(o.threshold));
  for (std::size_t i = 0; i < pts.size(); ++i) {
    responses[i] = 0;
    if (o.method == HarrisMethod::kCurvature) {
      responses[i] = normals[i].valid ? normals[i].curvature : 0.0f;
      continue;
    }
    if (!pts[i].allFinite()) continue;
    scratch.Clear();
    cloud.RadiusSearch(pts[i], o.radius, scratch);
    // The symmetric sum of n nᵀ: six products per neighbour instead of nine.
    float xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
    int count = 0;
    for (std::uint32_t j : scratch) {
      const Normal& nj = normals[j];
      if (!nj.valid) continue;
      const float x = nj.n.x(), y = nj.n.y(), z = nj.n.z();
      xx += x * x;
      xy += x * y;
      xz += x * z;
      yy += y * y;
      yz += y * z;
      zz += z * z;
      ++count;
    }
    if (count == 0) continue;
    Eigen::Matrix3f M;
    M << xx, xy, xz, xy, yy, yz, xz, yz, zz;
    M /= static_cast<float>(count);
    const float tr = M.trace();
    if (tr == 0.0f) continue;
    const float det = M.determinant();
    switch (o.method) {
      case HarrisMethod::kHarris:
        responses[i] = 0.04f + det - 0.04f * tr * tr;
        break;
      case HarrisMethod::kNoble:
        responses[i] = det / tr;
        break;
      case HarrisMethod::kLowe:
        responses[i] = det / (tr * tr);
        break;
      case HarrisMethod::kTomasi: {
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> eig;
        eig.computeDirect(M, Eigen::EigenvaluesOnly);
        responses[i] = eig.eigenvalues()[0];
        break;
      }
      case HarrisMethod::kCurvature:
        break;
    }
  }
}

std::size_t HarrisKeypoints(const KdTree& cloud, std::span<const Normal> normals,
                            const HarrisOptions& o, alloc::FixedVector<std::uint32_t>& scratch,
                            std::span<float> responses, alloc::FixedVector<Keypoint>& out) {
  HarrisResponses(cloud, normals, o, scratch, responses);
  const auto pts = cloud.points();
  out.Clear();
  std::size_t found = 0;
  bool replaced = false;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const float r = responses[i];
    if (!pts[i].allFinite() || !std::isfinite(r) || r < o.threshold) continue;
    if (o.non_max_suppression) {
      scratch.Clear();
      cloud.RadiusSearch(pts[i], o.radius, scratch);
      bool is_max = true;
      for (std::uint32_t j : scratch) is_max = is_max && !(responses[j] > r);
      if (!is_max) continue;
    }
    Keypoint k{pts[i], r, static_cast<std::uint32_t>(i)};
    if (o.refine) {
      // The point nearest all the neighbours' tangent planes, min Σ (nᵀ(x − q))², iterated on
      // the neighbourhood of the moving estimate (at most 10 times, until it moves ≤ 1 mm).
      for (int iter = 0; iter < 10; ++iter) {
        scratch.Clear();
        cloud.RadiusSearch(k.position, o.radius, scratch);
        Eigen::Matrix3f A = Eigen::Matrix3f::Zero();
        Eigen::Vector3f b = Eigen::Vector3f::Zero();
        for (std::uint32_t j : scratch) {
          if (!normals[j].valid) continue;
          const Eigen::Matrix3f nn = normals[j].n * normals[j].n.transpose();
          A += nn;
          b += nn * pts[j];
        }
        const Eigen::LDLT<Eigen::Matrix3f> ldlt(A);
        if (!(ldlt.rcond() > 1e-4f)) break;  // ill-conditioned (e.g. a plane): keep the point
        const Eigen::Vector3f next = ldlt.solve(b);
        const float moved = (next - k.position).squaredNorm();
        k.position = next;
        if (moved <= 1e-6f) break;
      }
    }
    ++found;
    if (!out.PushBack(k)) {
      // Full (counted as an overflow): the strongest are kept, so a capacity set small keeps
      // the most distinctive keypoints instead of those of the first scans.
      Keypoint* weakest =
          std::min_element(out.begin(), out.end(),
                           [](const auto& a, const auto& b) { return a.response < b.response; });
      if (weakest != out.end() && k.response > weakest->response) {
        *weakest = k;
        replaced = true;
      }
    }
  }
  if (replaced) {
    std::sort(out.begin(), out.end(),
              [](const Keypoint& a, const Keypoint& b) { return a.index < b.index; });
  }
  return found;
}

}  // namespace glossy::features
