// SPDX-License-Identifier: MIT
#pragma once

#include <span>
#include <utility>

#include "features/cloud_bundle.hpp"
#include "features/describe.hpp"
#include "features/harris.hpp"
#include "features/point_cloud_io.hpp"
#include "features/shot.hpp"

namespace glossy::tools {

/// A point cloud read from a file (with its origin) and its features::CloudBundle, for the tools
/// that describe clouds (glossy features, glossy vocab build).
class CloudFeatures {
 public:
  explicit CloudFeatures(features::PointCloud cloud);
  CloudFeatures(const CloudFeatures&) = delete;
  CloudFeatures& operator=(const CloudFeatures&) = delete;

  /// Builds the tree, the normals (facing the cloud's viewpoint) and the keypoints.
  [[nodiscard]] Status Compute(float normal_radius, const features::HarrisOptions& harris);

  /// features::Describe of the cloud (facing its viewpoint): the tree, normals and keypoints,
  /// and `on_descriptor(const ShotDescriptor&)` for each valid SHOT; returns how many.
  template <class OnDescriptor>
  [[nodiscard]] Result<std::size_t> Describe(const features::DescribeOptions& o,
                                             OnDescriptor&& on_descriptor) {
    GLOSSY_RETURN_IF_ERROR(bundle_.status());
    return features::Describe(*bundle_, cloud_.points, cloud_.viewpoint, o,
                              std::forward<OnDescriptor>(on_descriptor));
  }

  /// SHOT352 at `centre` (frame and descriptor with the same radius); false when invalid.
  bool Shot(const Eigen::Vector3f& centre, float radius, features::ShotDescriptor& out) {
    return bundle_->Shot(centre, radius, out);
  }

  const features::PointCloud& cloud() const { return cloud_; }
  std::span<const features::Normal> normals() const { return bundle_->normals(); }
  const alloc::FixedVector<features::Keypoint>& keypoints() const { return bundle_->keypoints(); }

 private:
  features::PointCloud cloud_;
  features::OwnedCloudBundle bundle_;
};

}  // namespace glossy::tools
