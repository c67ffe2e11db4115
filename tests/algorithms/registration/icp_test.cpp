// SPDX-License-Identifier: MIT
#include "registration/icp.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "features/point_cloud_io.hpp"
#include "shared_data.hpp"

namespace glossy::registration {
namespace {

struct Target {
  explicit Target(const std::vector<Eigen::Vector3f>& pts, float normal_radius = 0)
      : points(pts), memory(features::KdTree::RequiredBytes(pts.size()) + pts.size() * 4 + 256),
        arena(memory) {
    EXPECT_TRUE(tree.Init(arena, points.size()).ok());
    EXPECT_TRUE(tree.Build(points).ok());
    if (normal_radius > 0) {
      EXPECT_TRUE(scratch.Init(arena, points.size()).ok());
      normals.resize(points.size());
      features::EstimateNormals(tree, normal_radius, Eigen::Vector3f(0, 0, 10), scratch, normals);
    }
  }
  std::vector<Eigen::Vector3f> points;
  std::vector<std::byte> memory;
  alloc::Arena arena;
  features::KdTree tree;
  alloc::FixedVector<std::uint32_t> scratch;
  std::vector<features::Normal> normals;
};

std::vector<Eigen::Vector3f> Transformed(const std::vector<Eigen::Vector3f>& pts, const Eigen::Affine3f& T) {
  std::vector<Eigen::Vector3f> out;
  for (const auto& p : pts) out.push_back(T * p);
  return out;
}

// A wavy patch with bumps: well constrained in all six directions.
std::vector<Eigen::Vector3f> Surface() {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) {
      const float x = 0.05f * static_cast<float>(i), y = 0.05f * static_cast<float>(j);
      pts.emplace_back(x, y, 0.2f * std::sin(3 * x) * std::cos(2 * y) + 0.1f * x * y);
    }
  }
  return pts;
}

TEST(IcpReference, Bun0ToBun4MatchesPcl) {
  GLOSSY_REQUIRE_SHARED_DATA(src_path, "pointclouds/bun0.pcd");
  GLOSSY_REQUIRE_SHARED_DATA(dst_path, "pointclouds/bun4.pcd");
  const auto src = features::ReadPcd(src_path), dst = features::ReadPcd(dst_path);
  ASSERT_TRUE(src.ok() && dst.ok());
  Target target(dst->points);
  IcpOptions o;  // PCL's test: 50 iterations, ε = 1e-8, max correspondence 0.05
  const Result<IcpResult> r = Align(src->points, target.tree, {}, Mat4::Identity(), o);
  ASSERT_TRUE(r.ok()) << r.status().message();
  Mat4 expected;
  expected << 0.8806, 0.036481287, -0.4724, 0.03453,  //
      -0.02354, 0.9992, 0.03326, -0.001519,           //
      0.4732, -0.01817, 0.8808, 0.04116,              //
      0, 0, 0, 1;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 4; ++j) {
      EXPECT_NEAR(r->transform(i, j), expected(i, j), (i == 0 && j == 1) ? 1e-2 : 1e-3)
          << "(" << i << "," << j << ")\n" << r->transform;
    }
  }
}

TEST(IcpReference, PureShiftOfBun0IsRecovered) {
  GLOSSY_REQUIRE_SHARED_DATA(path, "pointclouds/bun0.pcd");
  const auto cloud = features::ReadPcd(path);
  ASSERT_TRUE(cloud.ok());
  Target target(cloud->points);
  std::vector<Eigen::Vector3f> shifted;
  for (const auto& p : cloud->points) shifted.push_back(p + Eigen::Vector3f(0, 0, 0.2f));
  IcpOptions o;
  o.max_correspondence_m = 0.5f;
  const Result<IcpResult> r = Align(shifted, target.tree, {}, Mat4::Identity(), o);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->transform(2, 3), -0.2, 2e-3);
  EXPECT_LT((r->transform.topLeftCorner<3, 3>() - Eigen::Matrix3d::Identity()).norm(), 2e-3);
  EXPECT_LT(r->fitness, 1e-6);
}

TEST(Icp, PointToPlaneRecoversAKnownTransform) {
  const std::vector<Eigen::Vector3f> surface = Surface();
  Target target(surface, 0.12f);
  const Eigen::Affine3f truth = Eigen::Translation3f(0.03f, -0.02f, 0.015f) *
                                Eigen::AngleAxisf(0.04f, Eigen::Vector3f(0.2f, 0.3f, 1).normalized());
  const std::vector<Eigen::Vector3f> source = Transformed(surface, truth.inverse());
  for (auto method : {IcpOptions::Method::kPointToPoint, IcpOptions::Method::kPointToPlane}) {
    IcpOptions o;
    o.method = method;
    o.max_correspondence_m = 0.2f;
    o.max_iterations = 100;
    const Result<IcpResult> r = Align(source, target.tree, target.normals, Mat4::Identity(), o);
    ASSERT_TRUE(r.ok());
    EXPECT_TRUE(r->converged);
    EXPECT_FALSE(r->degenerate);
    EXPECT_LT((r->transform - truth.matrix().cast<double>()).norm(), 2e-3) << static_cast<int>(method);
    EXPECT_GT(r->inlier_ratio, 0.95);
  }
}

TEST(Icp, TrimmingIgnoresOutliers) {
  const std::vector<Eigen::Vector3f> surface = Surface();
  Target target(surface);
  const Eigen::Affine3f truth(Eigen::Translation3f(0.02f, 0.01f, -0.01f));
  std::vector<Eigen::Vector3f> source = Transformed(surface, truth.inverse());
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 2.0f);
  for (int i = 0; i < 160; ++i) source.emplace_back(u(rng), u(rng), 0.12f);  // ~9% off-surface
  IcpOptions o;
  o.max_correspondence_m = 0.2f;
  o.max_iterations = 100;
  o.trim_fraction = 0.85;
  const Result<IcpResult> trimmed = Align(source, target.tree, {}, Mat4::Identity(), o);
  o.trim_fraction = 1.0;
  const Result<IcpResult> plain = Align(source, target.tree, {}, Mat4::Identity(), o);
  ASSERT_TRUE(trimmed.ok() && plain.ok());
  const double e_trim = (trimmed->transform - truth.matrix().cast<double>()).norm();
  const double e_plain = (plain->transform - truth.matrix().cast<double>()).norm();
  EXPECT_LT(e_trim, 5e-3);
  EXPECT_LT(e_trim, e_plain) << "the outliers pull the untrimmed estimate";
}

TEST(Icp, APlaneAgainstAShiftedPlaneIsDegenerate) {
  std::vector<Eigen::Vector3f> plane;
  for (int i = 0; i < 30; ++i) {
    for (int j = 0; j < 30; ++j) plane.emplace_back(0.05f * static_cast<float>(i), 0.05f * static_cast<float>(j), 0.0f);
  }
  Target target(plane, 0.12f);
  const std::vector<Eigen::Vector3f> shifted =
      Transformed(plane, Eigen::Affine3f(Eigen::Translation3f(0.3f, 0.1f, 0.02f)));
  for (auto method : {IcpOptions::Method::kPointToPoint, IcpOptions::Method::kPointToPlane}) {
    IcpOptions o;
    o.method = method;
    o.max_correspondence_m = 0.1f;
    const Result<IcpResult> r = Align(shifted, target.tree, target.normals, Mat4::Identity(), o);
    ASSERT_TRUE(r.ok());
    EXPECT_TRUE(r->degenerate) << "sliding along the plane is unconstrained; eigenvalues "
                               << r->eigenvalues.transpose();
    EXPECT_FALSE(r->converged) << "a degenerate match must not claim success";
  }
}

TEST(Icp, BadArgumentsAndNoOverlap) {
  const std::vector<Eigen::Vector3f> surface = Surface();
  Target target(surface);
  EXPECT_FALSE(Align({}, target.tree, {}, Mat4::Identity(), {}).ok());
  IcpOptions plane;
  plane.method = IcpOptions::Method::kPointToPlane;
  EXPECT_FALSE(Align(surface, target.tree, {}, Mat4::Identity(), plane).ok()) << "no normals";
  const std::vector<Eigen::Vector3f> far = Transformed(surface, Eigen::Affine3f(Eigen::Translation3f(10, 0, 0)));
  const Result<IcpResult> r = Align(far, target.tree, {}, Mat4::Identity(), {});
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->converged);
  EXPECT_EQ(r->inlier_ratio, 0.0);
}

}  // namespace
}  // namespace glossy::registration
