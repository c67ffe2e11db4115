// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <span>

#include "alloc/fixed_vector.hpp"
#include "features/kdtree.hpp"
#include "features/normals.hpp"

namespace glossy::features {

/// The response variants of PCL's HarrisKeypoint3D, over M = mean of n nᵀ of the normals
/// within the radius: HARRIS 0.04 + det M − 0.04 tr² M (PCL's formula, 0 on a plane), NOBLE
/// det/tr, LOWE det/tr², TOMASI λ_min, CURVATURE the point's own normal curvature.
enum class HarrisMethod : std::uint8_t { kHarris, kNoble, kLowe, kTomasi, kCurvature };

/// Harris3D settings; the defaults are PCL's except the radius.
struct HarrisOptions {
  float radius = 0.1f;
  float threshold = 0.0f;  ///< Points with a response below it are not keypoints.
  HarrisMethod method = HarrisMethod::kHarris;
  bool non_max_suppression = true;  ///< Keep a point unless a neighbour responds more.
  bool refine = true;  ///< Move each keypoint to the point nearest its neighbours' tangent planes.
};

/// Ok when `o` can be used: the radius as CheckRadius, a finite threshold; else an error naming
/// the field.
[[nodiscard]] Status Validate(const HarrisOptions& o);

/// A keypoint: its position (refined or the cloud point), response and cloud index.
struct Keypoint {
  Eigen::Vector3f position = Eigen::Vector3f::Zero();
  float response = 0;
  std::uint32_t index = 0;
};

/// The response of every point of the tree's cloud (float, as PCL); 0 where no neighbour has a
/// valid normal. `o` must pass Validate.
void HarrisResponses(const KdTree& cloud, std::span<const Normal> normals, const HarrisOptions& o,
                     alloc::FixedVector<std::uint32_t>& scratch, std::span<float> responses);

/// Keypoints of the tree's cloud in index order: responses, threshold, non-maximum suppression
/// within the radius, refinement. `responses` is scratch of one float per point. Returns how
/// many keypoints there are; those beyond out's capacity are counted in its overflow, and then
/// the strongest (by response) are kept, still in index order.
std::size_t HarrisKeypoints(const KdTree& cloud, std::span<const Normal> normals,
                            const HarrisOptions& o, alloc::FixedVector<std::uint32_t>& scratch,
                            std::span<float> responses, alloc::FixedVector<Keypoint>& out);

}  // namespace glossy::features
