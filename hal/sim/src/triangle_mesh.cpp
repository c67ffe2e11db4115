// SPDX-License-Identifier: MIT
// TriangleMesh: a bounding-volume hierarchy over a mesh's triangles and ray casts through it.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "hal/sim/world.hpp"
#include "ray_math.hpp"

namespace glossy::hal::sim {
namespace {

using internal::Facing;
using internal::kEps;

bool SlabHit(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Eigen::Vector3f& org,
             const Eigen::Vector3f& inv, float t_max) {
  float t0 = 0.0F, t1 = t_max;
  for (int a = 0; a < 3; ++a) {
    float n = (lo[a] - org[a]) * inv[a];
    float f = (hi[a] - org[a]) * inv[a];
    if (n > f) std::swap(n, f);
    t0 = std::max(t0, n);
    t1 = std::min(t1, f);
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace

// ---------------------------------------------------------------- TriangleMesh

void TriangleMesh::Build(std::vector<Vec3> corners) {
  corners_ = std::move(corners);
  const auto count = static_cast<std::uint32_t>(corners_.size() / 3);
  order_.resize(count);
  std::vector<Vec3> centroid(count);
  for (std::uint32_t i = 0; i < count; ++i) {
    order_[i] = i;
    centroid[i] = (corners_[3 * i] + corners_[3 * i + 1] + corners_[3 * i + 2]) / 3.0;
  }
  nodes_.clear();
  nodes_.reserve(2 * count + 1);
  centre_.setZero();
  for (const Vec3& c : centroid) centre_ += c / static_cast<double>(count);
  if (count > 0) BuildNode(0, count, centroid);
}

std::uint32_t TriangleMesh::BuildNode(std::uint32_t begin, std::uint32_t end,
                                      std::vector<Vec3>& centroid) {
  const auto index = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (std::uint32_t i = begin; i < end; ++i) {
    for (int k = 0; k < 3; ++k) {
      lo = lo.cwiseMin(corners_[3 * order_[i] + static_cast<std::uint32_t>(k)]);
      hi = hi.cwiseMax(corners_[3 * order_[i] + static_cast<std::uint32_t>(k)]);
    }
  }
  // Boxes are stored relative to the mesh's centre (float keeps ~1 µm resolution there even in
  // UTM-sized world coordinates), padded so they never cut the double-precision triangles.
  const Eigen::Vector3d rlo = lo - centre_, rhi = hi - centre_;
  const double pad = 1e-6 * (1.0 + std::max(rlo.cwiseAbs().maxCoeff(), rhi.cwiseAbs().maxCoeff()));
  nodes_[index].lo = (rlo.array() - pad).cast<float>();
  nodes_[index].hi = (rhi.array() + pad).cast<float>();
  if (end - begin <= 4) {
    nodes_[index].first = begin;
    nodes_[index].count = static_cast<std::uint16_t>(end - begin);
    return index;
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const std::uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(
      order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
      [&](std::uint32_t a, std::uint32_t b) { return centroid[a][axis] < centroid[b][axis]; });
  BuildNode(begin, mid, centroid);
  const std::uint32_t right = BuildNode(mid, end, centroid);
  nodes_[index].first = right;
  nodes_[index].count = 0;
  return index;
}

bool TriangleMesh::Cast(const Vec3& origin, const Vec3& dir, double max_range_m,
                        RayHit& hit) const noexcept {
  if (nodes_.empty()) return false;
  const Eigen::Vector3f org = (origin - centre_).cast<float>();
  Eigen::Vector3f inv;
  for (int a = 0; a < 3; ++a) {
    inv[a] = std::fabs(dir[a]) > 1e-12 ? static_cast<float>(1.0 / dir[a])
                                       : std::copysign(1e30F, static_cast<float>(dir[a]) + 0.0F);
  }
  bool have = false;
  double best = max_range_m;
  std::uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (!SlabHit(node.lo, node.hi, org, inv, static_cast<float>(best) + 1e-4F)) continue;
    if (node.count == 0) {
      const std::uint32_t self = static_cast<std::uint32_t>(&node - nodes_.data());
      if (top + 2 > 64) continue;  // Depth is bounded by log2(triangles) + 1; cannot happen.
      stack[top++] = node.first;
      stack[top++] = self + 1;
      continue;
    }
    for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
      const std::uint32_t tri = order_[i];
      const Vec3& a = corners_[3 * tri];
      const Vec3 e1 = corners_[3 * tri + 1] - a;
      const Vec3 e2 = corners_[3 * tri + 2] - a;
      const Vec3 pv = dir.cross(e2);
      const double det = e1.dot(pv);
      if (std::fabs(det) < 1e-14) continue;
      const double inv_det = 1.0 / det;
      const Vec3 tv = origin - a;
      const double u = tv.dot(pv) * inv_det;
      if (u < 0 || u > 1) continue;
      const Vec3 qv = tv.cross(e1);
      const double v = dir.dot(qv) * inv_det;
      if (v < 0 || u + v > 1) continue;
      const double t = e2.dot(qv) * inv_det;
      if (t <= kEps || t > best) continue;
      best = t;
      have = true;
      hit.distance_m = t;
      hit.normal = Facing(e1.cross(e2).normalized(), dir);
    }
  }
  return have;
}

}  // namespace glossy::hal::sim
