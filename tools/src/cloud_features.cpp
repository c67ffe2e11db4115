// SPDX-License-Identifier: MIT
#include "tools/cloud_features.hpp"

namespace glossy::tools {

CloudFeatures::CloudFeatures(features::PointCloud cloud)
    : cloud_(std::move(cloud)),
      memory_(features::KdTree::RequiredBytes(cloud_.points.size()) +
              features::ShotScratch::RequiredBytes(cloud_.points.size()) +
              cloud_.points.size() * sizeof(features::Keypoint) + 1024),
      arena_(memory_),
      normals_(cloud_.points.size()),
      responses_(cloud_.points.size()) {}

Status CloudFeatures::Compute(float normal_radius, const features::HarrisOptions& harris) {
  GLOSSY_RETURN_IF_ERROR(features::CheckRadius(normal_radius, "normal radius"));
  GLOSSY_RETURN_IF_ERROR(features::Validate(harris));
  const std::size_t n = cloud_.points.size();
  GLOSSY_RETURN_IF_ERROR(tree_.Init(arena_, n));
  GLOSSY_RETURN_IF_ERROR(scratch_.Init(arena_, n));
  GLOSSY_RETURN_IF_ERROR(keypoints_.Init(arena_, n));
  GLOSSY_RETURN_IF_ERROR(tree_.Build(cloud_.points));
  features::EstimateNormals(tree_, normal_radius, cloud_.viewpoint, scratch_.indices, normals_);
  features::HarrisKeypoints(tree_, normals_, harris, scratch_.indices, responses_, keypoints_);
  return Status::Ok();
}

bool CloudFeatures::Shot(const Eigen::Vector3f& centre, float radius,
                         features::ShotDescriptor& out) {
  features::LocalFrame frame;
  return features::ComputeShotAndFrame(tree_, normals_, centre, radius, scratch_, frame, out);
}

}  // namespace glossy::tools
