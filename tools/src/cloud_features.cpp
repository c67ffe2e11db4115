// SPDX-License-Identifier: MIT
#include "tools/cloud_features.hpp"

namespace glossy::tools {

CloudFeatures::CloudFeatures(features::PointCloud cloud)
    : cloud_(std::move(cloud)), bundle_(cloud_.points.size(), cloud_.points.size()) {}

Status CloudFeatures::Compute(float normal_radius, const features::HarrisOptions& harris) {
  GLOSSY_RETURN_IF_ERROR(bundle_.status());
  GLOSSY_RETURN_IF_ERROR(bundle_->SetPoints(cloud_.points));
  GLOSSY_RETURN_IF_ERROR(bundle_->ComputeNormals(normal_radius, cloud_.viewpoint));
  return bundle_->ComputeKeypoints(harris);
}

}  // namespace glossy::tools
