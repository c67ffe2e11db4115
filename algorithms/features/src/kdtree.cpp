// SPDX-License-Identifier: MIT
#include "features/kdtree.hpp"

#include <algorithm>

namespace glossy::features {
namespace {

float SqDist(const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return (a - b).squaredNorm(); }

}  // namespace

std::size_t KdTree::RequiredBytes(std::size_t max_points) {
  // A tree with leaves of ≥ 4 points (median split of > 8) has fewer than max_points/2 nodes.
  return max_points * (sizeof(std::uint32_t) + sizeof(Eigen::Vector3f)) +
         (max_points / 2 + 2) * sizeof(Node) + 3 * 64;
}

Status KdTree::Init(alloc::Arena& arena, std::size_t max_points) {
  if (max_points == 0 || max_points > UINT32_MAX / 2) {
    return Status::Error(ErrorCode::kInvalidArgument, "kd-tree: capacity %zu", max_points);
  }
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(perm_, max_points));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(sorted_, max_points));
  GLOSSY_RETURN_IF_ERROR(arena.AllocateInto(nodes_, max_points / 2 + 2));
  max_points_ = max_points;
  return Status::Ok();
}

Status KdTree::Build(std::span<const Eigen::Vector3f> points) {
  if (points.size() > max_points_) {
    points_ = {};
    return Status::Error(ErrorCode::kCapacityExceeded, "kd-tree: %zu points, capacity %zu",
                         points.size(), max_points_);
  }
  points_ = points;
  num_nodes_ = 0;
  for (std::uint32_t i = 0; i < points.size(); ++i) perm_[i] = i;
  if (!points.empty()) BuildNode(0, static_cast<std::uint32_t>(points.size()));
  for (std::uint32_t i = 0; i < points.size(); ++i) sorted_[i] = points[perm_[i]];
  return Status::Ok();
}

std::uint32_t KdTree::BuildNode(std::uint32_t begin, std::uint32_t end) {
  const auto id = static_cast<std::uint32_t>(num_nodes_++);
  GLOSSY_ASSERT(num_nodes_ <= nodes_.size(), "kd-tree node capacity %zu", nodes_.size());
  Node node;
  node.begin = begin;
  node.end = end;
  if (end - begin > kLeafSize) {
    Eigen::Vector3f lo = points_[perm_[begin]], hi = lo;
    for (std::uint32_t i = begin + 1; i < end; ++i) {
      lo = lo.cwiseMin(points_[perm_[i]]);
      hi = hi.cwiseMax(points_[perm_[i]]);
    }
    int dim = 0;
    (hi - lo).maxCoeff(&dim);
    const std::uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(
        perm_.begin() + begin, perm_.begin() + mid, perm_.begin() + end,
        [&](std::uint32_t a, std::uint32_t b) { return points_[a][dim] < points_[b][dim]; });
    node.dim = dim;
    node.split = points_[perm_[mid]][dim];
    nodes_[id] = node;
    const std::uint32_t left = BuildNode(begin, mid);
    const std::uint32_t right = BuildNode(mid, end);
    nodes_[id].left = left;
    nodes_[id].right = right;
    return id;
  }
  nodes_[id] = node;
  return id;
}

std::size_t KdTree::RadiusSearch(const Eigen::Vector3f& q, float radius,
                                 alloc::FixedVector<std::uint32_t>& out) const {
  if (points_.empty()) return 0;
  const float r2 = radius * radius;
  std::size_t found = 0;
  std::uint32_t stack[64];
  std::size_t top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    if (n.dim < 0) {
      for (std::uint32_t i = n.begin; i < n.end; ++i) {
        if (SqDist(sorted_[i], q) <= r2) {
          ++found;
          (void)out.PushBack(perm_[i]);
        }
      }
      continue;
    }
    const float d = q[n.dim] - n.split;
    // Points equal to the split value may lie on either side, so both sides are kept when
    // the query is within the radius of the plane.
    if (d <= radius) stack[top++] = n.left;
    if (d >= -radius) stack[top++] = n.right;
  }
  return found;
}

void KdTree::Nearest(const Eigen::Vector3f& q, std::size_t k,
                     alloc::FixedVector<std::uint32_t>& indices,
                     alloc::FixedVector<float>& sq_dists, float max_sq_dist) const {
  indices.Clear();
  sq_dists.Clear();
  if (points_.empty() || k == 0 || !(max_sq_dist >= 0)) return;
  k = std::min({k, points_.size(), indices.capacity(), sq_dists.capacity()});
  if (k == 0) return;  // no room to return anything
  // A sorted list of the best k so far (insertion; k is small). Until it is full the bound is
  // the worst distance admitted (a point at it included): a subtree whose plane is farther
  // holds no point within it, so the bound changes no point found, only the leaves visited.
  std::uint32_t stack[64];
  float stack_bound[64];
  std::size_t top = 0;
  stack[top] = 0;
  stack_bound[top++] = 0;
  auto worst = [&] { return indices.size() < k ? max_sq_dist : sq_dists.back(); };
  while (top > 0) {
    --top;
    if (stack_bound[top] > worst()) continue;
    const Node& n = nodes_[stack[top]];
    if (n.dim < 0) {
      for (std::uint32_t i = n.begin; i < n.end; ++i) {
        const float d2 = SqDist(sorted_[i], q);
        if (indices.size() < k ? d2 > max_sq_dist : d2 >= sq_dists.back()) continue;
        if (indices.size() < k) {
          (void)indices.PushBack(0);
          (void)sq_dists.PushBack(0);
        }
        std::size_t j = indices.size() - 1;
        while (j > 0 && sq_dists[j - 1] > d2) {
          sq_dists[j] = sq_dists[j - 1];
          indices[j] = indices[j - 1];
          --j;
        }
        sq_dists[j] = d2;
        indices[j] = perm_[i];
      }
      continue;
    }
    const float d = q[n.dim] - n.split;
    const std::uint32_t near = d <= 0 ? n.left : n.right;
    const std::uint32_t far = d <= 0 ? n.right : n.left;
    stack[top] = far;  // visited after the near side
    stack_bound[top++] = d * d;
    stack[top] = near;
    stack_bound[top++] = 0;
  }
}

bool KdTree::Nearest1(const Eigen::Vector3f& q, std::uint32_t* index, float* sq_dist,
                      float max_sq_dist) const {
  alloc::InlineVector<std::uint32_t, 1> i;
  alloc::InlineVector<float, 1> d;
  Nearest(q, 1, i, d, max_sq_dist);
  if (i.empty()) return false;
  *index = i[0];
  *sq_dist = d[0];
  return true;
}

}  // namespace glossy::features
