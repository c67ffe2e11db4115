// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <span>
#include <vector>

#include "alloc/arena.hpp"
#include "alloc/fixed_vector.hpp"
#include "alloc/status.hpp"
#include "features/harris.hpp"
#include "features/kdtree.hpp"
#include "features/normals.hpp"
#include "features/shot.hpp"

namespace glossy::features {

/// A point cloud with what the features stage derives from it, in storage sized once: the
/// points in their kd-tree, normals, Harris3D responses and keypoints, and the neighbour scratch
/// that normals, Harris3D and SHOT share. The mission's features stage holds one sized for a
/// submap; tools, tests and benches use OwnedCloudBundle. Nothing allocates after Init.
class CloudBundle {
 public:
  CloudBundle() = default;
  CloudBundle(const CloudBundle&) = delete;
  CloudBundle& operator=(const CloudBundle&) = delete;

  /// Arena bytes Init takes for clouds of up to `max_points` with up to `max_keypoints`.
  [[nodiscard]] static std::size_t RequiredBytes(std::size_t max_points,
                                                 std::size_t max_keypoints) noexcept;

  /// Takes the storage from `arena`; call once.
  [[nodiscard]] Status Init(alloc::Arena& arena, std::size_t max_points, std::size_t max_keypoints);

  /// Takes `points` (at most max_points) and builds the kd-tree; clears normals and keypoints.
  [[nodiscard]] Status SetPoints(std::span<const Eigen::Vector3f> points);

  /// Normals by PCA over the neighbours within `radius`, facing `viewpoint` (PCL's convention).
  [[nodiscard]] Status ComputeNormals(float radius, const Eigen::Vector3f& viewpoint);

  /// Harris3D keypoints over the normals (ComputeNormals first).
  [[nodiscard]] Status ComputeKeypoints(const HarrisOptions& options);

  /// SHOT352 at `centre` with its local frame, both with `radius`; false when invalid.
  bool Shot(const Eigen::Vector3f& centre, float radius, ShotDescriptor& out);

  [[nodiscard]] std::size_t size() const noexcept { return tree_.size(); }
  [[nodiscard]] std::span<const Eigen::Vector3f> points() const noexcept { return tree_.points(); }
  [[nodiscard]] const KdTree& tree() const noexcept { return tree_; }
  [[nodiscard]] std::span<const Normal> normals() const noexcept { return normals_.span(); }
  [[nodiscard]] std::span<const float> responses() const noexcept { return responses_.span(); }
  [[nodiscard]] const alloc::FixedVector<Keypoint>& keypoints() const noexcept {
    return keypoints_;
  }
  /// The shared neighbour scratch (its `indices` serve normals and radius searches).
  [[nodiscard]] ShotScratch& scratch() noexcept { return scratch_; }

 private:
  KdTree tree_;
  ShotScratch scratch_;
  alloc::FixedVector<Normal> normals_;
  alloc::FixedVector<float> responses_;
  alloc::FixedVector<Keypoint> keypoints_;
  bool have_normals_ = false;
};

/// A CloudBundle with its own storage (exactly RequiredBytes, on the heap at construction).
class OwnedCloudBundle {
 public:
  /// Sized for `max_points` and `max_keypoints`; status() says whether Init succeeded.
  OwnedCloudBundle(std::size_t max_points, std::size_t max_keypoints);
  /// Sized for and holding `points` (the kd-tree is built), with room for as many keypoints.
  explicit OwnedCloudBundle(std::span<const Eigen::Vector3f> points);

  [[nodiscard]] const Status& status() const noexcept { return status_; }
  CloudBundle& operator*() noexcept { return bundle_; }
  CloudBundle* operator->() noexcept { return &bundle_; }
  const CloudBundle& operator*() const noexcept { return bundle_; }
  const CloudBundle* operator->() const noexcept { return &bundle_; }

 private:
  std::vector<std::byte> memory_;
  alloc::Arena arena_;
  CloudBundle bundle_;
  Status status_;
};

}  // namespace glossy::features
