// SPDX-License-Identifier: MIT
#include "features/cloud_bundle.hpp"

namespace glossy::features {
namespace {

// Bytes of an arena array of `n` T, with the worst-case padding to its alignment.
template <class T>
std::size_t ArrayBytes(std::size_t n) {
  return n * sizeof(T) + alignof(T) - 1;
}

}  // namespace

std::size_t CloudBundle::RequiredBytes(std::size_t max_points, std::size_t max_keypoints) noexcept {
  return KdTree::RequiredBytes(max_points) + ShotScratch::RequiredBytes(max_points) +
         ArrayBytes<Normal>(max_points) + ArrayBytes<float>(max_points) +
         ArrayBytes<Keypoint>(max_keypoints);
}

Status CloudBundle::Init(alloc::Arena& arena, std::size_t max_points, std::size_t max_keypoints) {
  GLOSSY_RETURN_IF_ERROR(tree_.Init(arena, max_points));
  GLOSSY_RETURN_IF_ERROR(scratch_.Init(arena, max_points));
  GLOSSY_RETURN_IF_ERROR(normals_.Init(arena, max_points));
  GLOSSY_RETURN_IF_ERROR(responses_.Init(arena, max_points));
  return keypoints_.Init(arena, max_keypoints);
}

Status CloudBundle::SetPoints(std::span<const Eigen::Vector3f> points) {
  normals_.Clear();
  responses_.Clear();
  keypoints_.Clear();
  have_normals_ = false;
  return tree_.Build(points);
}

Status CloudBundle::ComputeNormals(float radius, const Eigen::Vector3f& viewpoint) {
  GLOSSY_RETURN_IF_ERROR(CheckRadius(radius, "normal radius"));
  if (!normals_.Resize(tree_.size())) {
    return Status::Error(ErrorCode::kCapacityExceeded, "cloud bundle: %zu points, room for %zu",
                         tree_.size(), normals_.capacity());
  }
  EstimateNormals(tree_, radius, viewpoint, scratch_.indices, normals_.span());
  have_normals_ = true;
  return Status::Ok();
}

Status CloudBundle::ComputeKeypoints(const HarrisOptions& options) {
  GLOSSY_RETURN_IF_ERROR(Validate(options));
  if (!have_normals_) {
    return Status::Error(ErrorCode::kFailedPrecondition,
                         "cloud bundle: keypoints need the normals first");
  }
  if (!responses_.Resize(tree_.size())) {
    return Status::Error(ErrorCode::kCapacityExceeded, "cloud bundle: %zu points, room for %zu",
                         tree_.size(), responses_.capacity());
  }
  keypoints_.Clear();
  HarrisKeypoints(tree_, normals_.span(), options, scratch_.indices, responses_.span(), keypoints_);
  return Status::Ok();
}

bool CloudBundle::Shot(const Eigen::Vector3f& centre, float radius, ShotDescriptor& out) {
  LocalFrame frame;
  return ComputeShotAndFrame(tree_, normals_.span(), centre, radius, scratch_, frame, out);
}

OwnedCloudBundle::OwnedCloudBundle(std::size_t max_points, std::size_t max_keypoints)
    : memory_(CloudBundle::RequiredBytes(max_points, max_keypoints)), arena_(memory_) {
  status_ = bundle_.Init(arena_, max_points, max_keypoints);
}

OwnedCloudBundle::OwnedCloudBundle(std::span<const Eigen::Vector3f> points)
    : OwnedCloudBundle(points.size(), points.size()) {
  if (status_.ok()) status_ = bundle_.SetPoints(points);
}

}  // namespace glossy::features
