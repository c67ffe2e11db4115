// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <vector>

#include "alloc/arena.hpp"
#include "features/harris.hpp"
#include "features/point_cloud_io.hpp"
#include "features/shot.hpp"

namespace glossy::tools {

/// A point cloud with its kd-tree, normals and Harris3D keypoints, for the tools that describe
/// clouds (glossy features, glossy vocab build).
class CloudFeatures {
 public:
  explicit CloudFeatures(features::PointCloud cloud);
  CloudFeatures(const CloudFeatures&) = delete;
  CloudFeatures& operator=(const CloudFeatures&) = delete;

  /// Builds the tree, the normals (facing the cloud's viewpoint) and the keypoints.
  [[nodiscard]] Status Compute(float normal_radius, const features::HarrisOptions& harris);

  /// SHOT352 at `centre` (frame and descriptor with the same radius); false when invalid.
  bool Shot(const Eigen::Vector3f& centre, float radius, features::ShotDescriptor& out);

  const features::PointCloud& cloud() const { return cloud_; }
  const std::vector<features::Normal>& normals() const { return normals_; }
  const alloc::FixedVector<features::Keypoint>& keypoints() const { return keypoints_; }

 private:
  features::PointCloud cloud_;
  std::vector<std::byte> memory_;
  alloc::Arena arena_;
  features::KdTree tree_;
  features::ShotScratch scratch_;
  alloc::FixedVector<features::Keypoint> keypoints_;
  std::vector<features::Normal> normals_;
  std::vector<float> responses_;
};

}  // namespace glossy::tools
