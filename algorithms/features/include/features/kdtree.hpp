// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include "alloc/arena.hpp"
#include "alloc/fixed_vector.hpp"
#include "alloc/status.hpp"

namespace glossy::features {

/// A 3D kd-tree over a point array (not copied: the points must outlive the tree), with radius
/// and k-nearest queries. Its nodes and index permutation come from an arena sized for the
/// largest cloud at start; Build is called again for every submap and never allocates.
class KdTree {
 public:
  KdTree() = default;
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  /// Arena bytes for clouds of up to `max_points`.
  static std::size_t RequiredBytes(std::size_t max_points);

  [[nodiscard]] Status Init(alloc::Arena& arena, std::size_t max_points);

  /// Builds the tree over `points` (median splits on the widest axis, leaves of ≤ 8 points).
  [[nodiscard]] Status Build(std::span<const Eigen::Vector3f> points);

  /// Appends to `out` the indices of all points with ‖p − q‖² ≤ radius² (in no particular
  /// order) and returns how many there are; when `out` fills up, the rest are counted but not
  /// stored (out's overflow counter says how many).
  std::size_t RadiusSearch(const Eigen::Vector3f& q, float radius,
                           alloc::FixedVector<std::uint32_t>& out) const;

  /// The k nearest points to q, nearest first (fewer when the cloud is smaller, or when fewer
  /// lie within max_sq_dist of q, squared): indices in `indices`, squared distances in
  /// `sq_dists` (both resized to the count found; both need capacity ≥ k). The bound changes
  /// none of the points found within it, only how far the search goes. The default, the
  /// largest float, admits every finite distance (an infinite one is never a neighbour).
  void Nearest(const Eigen::Vector3f& q, std::size_t k, alloc::FixedVector<std::uint32_t>& indices,
               alloc::FixedVector<float>& sq_dists,
               float max_sq_dist = std::numeric_limits<float>::max()) const;

  /// The nearest point (index) and its squared distance among those within max_sq_dist of q
  /// (squared); false when there is none (an empty tree, or nothing that close). The same point
  /// as Nearest(q, 1) whenever that one is within the bound, but a query far from the cloud
  /// stops at the bound instead of searching every leaf nearer than its nearest point.
  bool Nearest1(const Eigen::Vector3f& q, std::uint32_t* index, float* sq_dist,
                float max_sq_dist = std::numeric_limits<float>::max()) const;

  [[nodiscard]] std::size_t size() const { return points_.size(); }
  [[nodiscard]] std::span<const Eigen::Vector3f> points() const { return points_; }

 private:
  struct Node {
    float split = 0;
    std::int32_t dim = -1;             // -1: leaf
    std::uint32_t begin = 0, end = 0;  // leaf: range of perm_
    std::uint32_t left = 0, right = 0;
  };
  static constexpr std::size_t kLeafSize = 16;

  std::uint32_t BuildNode(std::uint32_t begin, std::uint32_t end);

  std::span<const Eigen::Vector3f> points_;
  std::span<std::uint32_t> perm_;
  std::span<Eigen::Vector3f> sorted_;  // points_ in leaf order: leaf scans read memory in sequence
  std::span<Node> nodes_;
  std::size_t num_nodes_ = 0;
  std::size_t max_points_ = 0;
};

}  // namespace glossy::features
