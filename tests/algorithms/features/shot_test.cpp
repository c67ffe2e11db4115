// SPDX-License-Identifier: MIT
#include "features/shot.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "features/cloud_bundle.hpp"
#include "features/point_cloud_io.hpp"
#include "no_allocation.hpp"
#include "shared_data.hpp"

namespace glossy::features {
namespace {

// A cloud with its kd-tree, normals and SHOT scratch.
struct Surface {
  explicit Surface(std::vector<Eigen::Vector3f> pts, float normal_radius, Eigen::Vector3f viewpoint)
      : points(std::move(pts)), bundle(points), tree(bundle->tree()), scratch(bundle->scratch()) {
    EXPECT_TRUE(bundle.status().ok()) << bundle.status().c_str();
    EXPECT_TRUE(bundle->ComputeNormals(normal_radius, viewpoint).ok());
    normals = bundle->normals();
  }
  std::vector<Eigen::Vector3f> points;
  OwnedCloudBundle bundle;
  const KdTree& tree;
  ShotScratch& scratch;
  std::span<const Normal> normals;
};

TEST(ShotReference, LocalFrameOfBun0MatchesPcl) {
  GLOSSY_REQUIRE_SHARED_DATA(path, "pointclouds/bun0.pcd");
  const auto cloud = ReadPcd(path);
  ASSERT_TRUE(cloud.ok());
  Surface s(cloud->points, 0.04f, cloud->viewpoint);
  EXPECT_FALSE(ComputeShotFrame(s.tree, s.points[24], 0.01f, s.scratch).valid)
      << "too few neighbours at radius 0.01";
  const struct {
    std::size_t i;
    Eigen::Vector3f x, y, z;
  } expected[] = {{15,
                   {-0.849213f, 0.528016f, 0.00593846f},
                   {0.274564f, 0.451135f, -0.849171f},
                   {-0.451055f, -0.719497f, -0.528084f}},
                  {45,
                   {0.950556f, 0.0673042f, 0.303171f},
                   {0.156242f, -0.947328f, -0.279569f},
                   {0.268386f, 0.313114f, -0.911004f}}};
  for (const auto& e : expected) {
    const LocalFrame f = ComputeShotFrame(s.tree, s.points[e.i], 0.01f, s.scratch);
    ASSERT_TRUE(f.valid) << e.i;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(f.x[k], e.x[k], 1e-3) << "point " << e.i << " x[" << k << "]";
      EXPECT_NEAR(f.y[k], e.y[k], 1e-3) << "point " << e.i << " y[" << k << "]";
      EXPECT_NEAR(f.z[k], e.z[k], 1e-3) << "point " << e.i << " z[" << k << "]";
    }
  }
}

TEST(ShotReference, DescriptorOfBun0Point103MatchesPcl) {
  GLOSSY_REQUIRE_SHARED_DATA(path, "pointclouds/bun0.pcd");
  const auto cloud = ReadPcd(path);
  ASSERT_TRUE(cloud.ok());
  Surface s(cloud->points, 0.04f, cloud->viewpoint);
  // Every point gets a descriptor (397 in PCL's test); point 103 is checked value by value.
  std::size_t valid = 0;
  ShotDescriptor d103{};
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    const LocalFrame f = ComputeShotFrame(s.tree, s.points[i], 0.04f, s.scratch);
    ShotDescriptor d;
    if (ComputeShot(s.tree, s.normals, s.points[i], f, 0.04f, s.scratch, d)) ++valid;
    if (i == 103) d103 = d;
  }
  EXPECT_EQ(valid, 397u);
  // The one-search path gives the same frame and descriptor.
  LocalFrame f2;
  ShotDescriptor d2;
  ASSERT_TRUE(ComputeShotAndFrame(s.tree, s.normals, s.points[103], 0.04f, s.scratch, f2, d2));
  for (std::size_t k = 0; k < kShotSize; ++k) ASSERT_EQ(d2[k], d103[k]) << k;
  const std::pair<std::size_t, float> expected[] = {
      {9, 0.0072018504f}, {10, 0.0023103887f}, {11, 0.0024724449f}, {19, 0.0031367359f},
      {20, 0.17439659f},  {21, 0.06542316f},   {42, 0.013304681f},  {53, 0.0073520984f},
      {54, 0.013584172f}, {55, 0.0050609680f}};
  for (const auto& [k, v] : expected) EXPECT_NEAR(d103[k], v, 1e-4) << "descriptor[" << k << "]";
}

TEST(ShotReference, SubsetsAndSearchSurfacesGiveIdenticalDescriptors) {
  GLOSSY_REQUIRE_SHARED_DATA(path, "pointclouds/bun0.pcd");
  const auto cloud = ReadPcd(path);
  ASSERT_TRUE(cloud.ok());
  Surface full(cloud->points, 0.04f, cloud->viewpoint);
  // Every third point, computed (a) on the full cloud and (b) as a sub-cloud whose search
  // surface is the full cloud: the descriptors must be identical bit for bit.
  for (std::size_t i = 0; i < full.points.size(); i += 3) {
    const LocalFrame fa = ComputeShotFrame(full.tree, full.points[i], 0.04f, full.scratch);
    ShotDescriptor a, b;
    const bool va =
        ComputeShot(full.tree, full.normals, full.points[i], fa, 0.04f, full.scratch, a);
    const Eigen::Vector3f centre = cloud->points[i];  // the sub-cloud's own copy of the point
    const LocalFrame fb = ComputeShotFrame(full.tree, centre, 0.04f, full.scratch);
    const bool vb = ComputeShot(full.tree, full.normals, centre, fb, 0.04f, full.scratch, b);
    ASSERT_EQ(va, vb);
    if (va) {
      for (std::size_t k = 0; k < kShotSize; ++k) ASSERT_EQ(a[k], b[k]) << i << " " << k;
    }
  }
}

// Descriptor distances between the same points of a bumpy synthetic surface and of its image
// under `move` (a rigid motion applied in double precision, then rounded to float).
std::vector<double> ShotDistancesUnder(const Eigen::Affine3d& move) {
  std::vector<Eigen::Vector3f> pts, moved;
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-1, 1);
  for (int i = 0; i < 3000; ++i) {
    const float x = u(rng), y = u(rng);
    pts.emplace_back(x, y, 0.3f * std::sin(3 * x) * std::cos(2 * y) + 0.2f * x * x);
    moved.push_back((move * pts.back().cast<double>()).cast<float>());
  }
  const Eigen::Vector3f view(0, 0, 5);
  Surface a(pts, 0.15f, view), b(moved, 0.15f, (move * view.cast<double>()).cast<float>());
  std::vector<double> out;
  for (std::size_t i = 0; i < 3000; i += 37) {
    const LocalFrame fa = ComputeShotFrame(a.tree, a.points[i], 0.3f, a.scratch);
    const LocalFrame fb = ComputeShotFrame(b.tree, b.points[i], 0.3f, b.scratch);
    ShotDescriptor da, db;
    EXPECT_TRUE(ComputeShot(a.tree, a.normals, a.points[i], fa, 0.3f, a.scratch, da));
    EXPECT_TRUE(ComputeShot(b.tree, b.normals, b.points[i], fb, 0.3f, b.scratch, db));
    double dist2 = 0;
    for (std::size_t k = 0; k < kShotSize; ++k)
      dist2 += std::pow(static_cast<double>(da[k] - db[k]), 2);
    out.push_back(std::sqrt(dist2));
  }
  return out;
}

TEST(Shot, InvariantToRigidMotions) {
  // A rotation by a signed permutation is exact in floating point: every descriptor agrees.
  Eigen::Matrix3d P;
  P << 0, -1, 0, 0, 0, 1, -1, 0, 0;
  Eigen::Affine3d exact = Eigen::Affine3d::Identity();
  exact.linear() = P;
  for (double d : ShotDistancesUnder(exact)) EXPECT_LT(d, 1e-5);
  // A general motion moves points by float rounding (~1e-7). The descriptor is continuous in
  // its inputs except at PCL's cosine-bin wrap (a vote past bin 9.5 goes to slot 0, not 10),
  // which we reproduce; a neighbour within rounding of that edge can shift a descriptor by
  // ~1e-4. So: nearly all below 1e-5, none far off.
  const Eigen::Affine3d general =
      Eigen::Translation3d(0.5, -1.0, 2.0) *
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized());
  const std::vector<double> d = ShotDistancesUnder(general);
  const auto below = std::count_if(d.begin(), d.end(), [](double x) { return x < 1e-5; });
  EXPECT_GE(static_cast<double>(below), 0.9 * static_cast<double>(d.size()));
  EXPECT_LT(*std::max_element(d.begin(), d.end()), 1e-3);
}

TEST(Shot, InvalidFramesAreNeverUsedAndNothingAllocates) {
  std::vector<Eigen::Vector3f> pts = {{0, 0, 0}, {0.1f, 0, 0}, {0, 0.1f, 0}, {5, 5, 5}};
  Surface s(pts, 0.5f, Eigen::Vector3f(0, 0, 1));
  glossy::testing::ScopedNoAllocation guard("shot");
  const LocalFrame f = ComputeShotFrame(s.tree, pts[0], 0.5f, s.scratch);
  EXPECT_FALSE(f.valid) << "2 neighbours";
  ShotDescriptor d;
  d.fill(7.0f);
  EXPECT_FALSE(ComputeShot(s.tree, s.normals, pts[0], f, 0.5f, s.scratch, d));
  EXPECT_EQ(d[0], 7.0f) << "an invalid descriptor is not written";
}

}  // namespace
}  // namespace glossy::features
