// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <span>
#include <utility>

#include "alloc/status.hpp"
#include "features/cloud_bundle.hpp"
#include "features/harris.hpp"
#include "features/shot.hpp"

namespace glossy::features {

/// How a submap cloud becomes SHOT descriptors (Section III-A): the normals' PCA radius, the
/// Harris3D keypoint settings and the SHOT support radius. The defaults are the "features" block
/// of config/default.json (docs/features.md, "Submap features and the default vocabulary");
/// the mission takes them from the configuration (mission::DescribeOptionsFromConfig).
struct DescribeOptions {
  float normal_radius_m = 0.1f;
  HarrisOptions harris{.radius = 0.08f, .threshold = 1e-6f};
  float shot_radius_m = 0.4f;
};

/// Ok when `o` can be used: each radius as CheckRadius, the Harris options as Validate; else an
/// error naming the field.
[[nodiscard]] Status Validate(const DescribeOptions& o);

/// The one path from a submap cloud to its descriptors, shared by the mission pipeline,
/// `glossy vocab` and `glossy features`: takes `points` into `bundle` (its kd-tree), normals over
/// o.normal_radius_m facing `viewpoint`, Harris3D keypoints with o.harris, then SHOT352 (frame
/// and descriptor with o.shot_radius_m) at each keypoint, calling
/// `on_descriptor(const ShotDescriptor&)` for every valid one in keypoint order. Returns how
/// many descriptors were passed on. Keypoints beyond the bundle's keypoint capacity are dropped
/// (the strongest kept) and counted in bundle.keypoints().Stats().overflows. Allocates nothing
/// itself: `bundle` is sized by the caller (CloudBundle::RequiredBytes).
template <class OnDescriptor>
[[nodiscard]] Result<std::size_t> Describe(CloudBundle& bundle,
                                           std::span<const Eigen::Vector3f> points,
                                           const Eigen::Vector3f& viewpoint,
                                           const DescribeOptions& o, OnDescriptor&& on_descriptor) {
  GLOSSY_RETURN_IF_ERROR(Validate(o));
  GLOSSY_RETURN_IF_ERROR(bundle.SetPoints(points));
  GLOSSY_RETURN_IF_ERROR(bundle.ComputeNormals(o.normal_radius_m, viewpoint));
  GLOSSY_RETURN_IF_ERROR(bundle.ComputeKeypoints(o.harris));
  std::size_t described = 0;
  ShotDescriptor d;
  for (const Keypoint& k : bundle.keypoints()) {
    if (!bundle.Shot(k.position, o.shot_radius_m, d)) continue;
    on_descriptor(std::as_const(d));
    ++described;
  }
  return described;
}

}  // namespace glossy::features
