// SPDX-License-Identifier: MIT
#include "registration/icp.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "features/cloud_bundle.hpp"
#include "features/point_cloud_io.hpp"
#include "shared_data.hpp"
#include "temp_path.hpp"

namespace glossy::registration {
namespace {

struct Target {
  explicit Target(const std::vector<Eigen::Vector3f>& pts, float normal_radius = 0)
      : bundle(pts), tree(bundle->tree()) {
    EXPECT_TRUE(bundle.status().ok()) << bundle.status().c_str();
    if (normal_radius > 0) {
      EXPECT_TRUE(bundle->ComputeNormals(normal_radius, Eigen::Vector3f(0, 0, 10)).ok());
      normals = bundle->normals();
    }
  }
  features::OwnedCloudBundle bundle;
  const features::KdTree& tree;
  std::span<const features::Normal> normals;
};

std::vector<Eigen::Vector3f> Transformed(const std::vector<Eigen::Vector3f>& pts,
                                         const Eigen::Affine3f& T) {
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
          << "(" << i << "," << j << ")\n"
          << r->transform;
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
  const Eigen::Affine3f truth =
      Eigen::Translation3f(0.03f, -0.02f, 0.015f) *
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
    EXPECT_LT((r->transform - truth.matrix().cast<double>()).norm(), 2e-3)
        << static_cast<int>(method);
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

// A flat 1.5 m × 1.5 m patch at z = 0 on a 5 cm grid.
std::vector<Eigen::Vector3f> FlatPatch() {
  std::vector<Eigen::Vector3f> plane;
  for (int i = 0; i < 30; ++i) {
    for (int j = 0; j < 30; ++j)
      plane.emplace_back(0.05f * static_cast<float>(i), 0.05f * static_cast<float>(j), 0.0f);
  }
  return plane;
}

TEST(Icp, APlaneAgainstAShiftedPlaneIsDegenerate) {
  const std::vector<Eigen::Vector3f> plane = FlatPatch();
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

// A horizontal translation and a turn about the vertical (degrees).
Eigen::Affine3f XyhMotion(float x, float y, float yaw_deg) {
  return Eigen::Translation3f(x, y, 0.0f) *
         Eigen::AngleAxisf(yaw_deg * 3.14159265f / 180, Eigen::Vector3f::UnitZ());
}

// Point-to-plane with the loop closer's degeneracy gate, reach 0.2 m, up to 100 iterations.
IcpOptions WallOptions() {
  IcpOptions o;
  o.method = IcpOptions::Method::kPointToPlane;
  o.max_correspondence_m = 0.2f;
  o.max_iterations = 100;
  o.degeneracy_ratio = 1e-3;
  return o;
}

// Two vertical walls meeting at a corner, no floor: nothing constrains depth, so the six-motion
// match is degenerate; solving x, y and the rotation about the vertical (depth, roll and pitch
// held as the initial guess has them) recovers those three exactly, whatever the depth offset.
TEST(Icp, WallsWithoutAFloorAreDegenerateInSixMotionsButNotInXyh) {
  std::vector<Eigen::Vector3f> walls;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 30; ++j) {
      const float a = 0.05f * static_cast<float>(i), z = 0.05f * static_cast<float>(j);
      walls.emplace_back(0.0f, a, z);
      if (i > 0) walls.emplace_back(a, 0.0f, z);
    }
  }
  Target target(walls, 0.12f);
  const Eigen::Affine3f truth = XyhMotion(0.04f, -0.03f, 2.0f);
  const std::vector<Eigen::Vector3f> source = Transformed(walls, truth.inverse());
  IcpOptions o = WallOptions();
  const Result<IcpResult> six = Align(source, target.tree, target.normals, Mat4::Identity(), o);
  ASSERT_TRUE(six.ok());
  EXPECT_TRUE(six->degenerate) << "depth is unconstrained by vertical walls";
  EXPECT_LT(six->solved_ratio, 1e-3);
  o.solve_xyh = true;
  for (const double dz : {0.0, 0.1}) {
    Mat4 initial = Mat4::Identity();
    initial(2, 3) = dz;
    const Result<IcpResult> r = Align(source, target.tree, target.normals, initial, o);
    ASSERT_TRUE(r.ok());
    EXPECT_TRUE(r->converged) << dz;
    EXPECT_FALSE(r->degenerate) << "ratio " << r->solved_ratio;
    Mat4 expected = truth.matrix().cast<double>();
    expected(2, 3) = dz;  // held where the initial guess put it
    EXPECT_LT((r->transform - expected).norm(), 1e-3) << dz << "\n" << r->transform;
    EXPECT_NEAR(r->transform(2, 3), dz, 1e-12);
  }
  // A floor alone constrains none of the three: degenerate against its own depth constraint.
  const std::vector<Eigen::Vector3f> floor = FlatPatch();
  Target floor_target(floor, 0.12f);
  const std::vector<Eigen::Vector3f> moved =
      Transformed(floor, Eigen::Affine3f(Eigen::Translation3f(0.1f, 0.05f, 0.0f)));
  const Result<IcpResult> f =
      Align(moved, floor_target.tree, floor_target.normals, Mat4::Identity(), o);
  ASSERT_TRUE(f.ok());
  EXPECT_TRUE(f->degenerate) << "ratio " << f->solved_ratio;
  EXPECT_FALSE(f->converged);
}

// One vertical wall (normal x): x and the rotation about the vertical are fixed, the slide
// along it (y) is free. hold_weak keeps y where the initial guess had it and reports it as held;
// without hold_weak the match is degenerate.
TEST(Icp, HoldWeakKeepsTheSlideAlongAWallAtTheInitialGuess) {
  std::vector<Eigen::Vector3f> wall;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 30; ++j)
      wall.emplace_back(0.0f, 0.05f * static_cast<float>(i), 0.05f * static_cast<float>(j));
  }
  Target target(wall, 0.12f);
  const Eigen::Affine3f truth = XyhMotion(0.04f, 0.2f, 1.5f);
  const std::vector<Eigen::Vector3f> source = Transformed(wall, truth.inverse());
  IcpOptions o = WallOptions();
  o.solve_xyh = true;
  const Result<IcpResult> free = Align(source, target.tree, target.normals, Mat4::Identity(), o);
  ASSERT_TRUE(free.ok());
  EXPECT_TRUE(free->degenerate);
  EXPECT_EQ(free->held.squaredNorm(), 0.0);
  o.hold_weak = true;
  const Result<IcpResult> r = Align(source, target.tree, target.normals, Mat4::Identity(), o);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->converged);
  EXPECT_FALSE(r->degenerate) << "ratio " << r->solved_ratio;
  EXPECT_NEAR(std::abs(r->held[1]), 1.0, 1e-6) << r->held.transpose();  // δt_y
  // The rotation and the offset from the wall are the truth's; every source point lies on it.
  const Eigen::Matrix3d R = r->transform.topLeftCorner<3, 3>();
  EXPECT_LT((R - truth.rotation().cast<double>()).norm(), 1e-4);
  double worst = 0;
  for (const Eigen::Vector3f& p : source) {
    const Eigen::Vector3d q = R * p.cast<double>() + r->transform.topRightCorner<3, 1>();
    worst = std::max(worst, std::abs(q.x()));
  }
  EXPECT_LT(worst, 1e-4);
  // Along the wall nothing moved: the rotation about the centroid (0, 0.975, 0.725) is the only
  // y motion (and the x steps turned by the later rotation steps, under 2 mm), so y is where
  // that rotation alone puts it, not the truth's 0.2 m.
  const Eigen::Vector3d c(0.0, 0.975, 0.725);
  EXPECT_NEAR(r->transform(1, 3), (c - R * c).y(), 2e-3);
  EXPECT_NEAR(r->transform(2, 3), 0.0, 1e-12);
  o.solve_xyh = false;
  EXPECT_EQ(Validate(o).message(), "icp: hold_weak must be false without solve_xyh, not 1");
}

TEST(Icp, BadArgumentsAndNoOverlap) {
  const std::vector<Eigen::Vector3f> surface = Surface();
  Target target(surface);
  EXPECT_FALSE(Align({}, target.tree, {}, Mat4::Identity(), {}).ok());
  IcpOptions plane;
  plane.method = IcpOptions::Method::kPointToPlane;
  EXPECT_FALSE(Align(surface, target.tree, {}, Mat4::Identity(), plane).ok()) << "no normals";
  const std::vector<Eigen::Vector3f> far =
      Transformed(surface, Eigen::Affine3f(Eigen::Translation3f(10, 0, 0)));
  const Result<IcpResult> r = Align(far, target.tree, {}, Mat4::Identity(), {});
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->converged);
  EXPECT_EQ(r->inlier_ratio, 0.0);
}

// Writes `points` + `offset` as a binary PCD of F 4 or F 8 fields, the sum taken in double.
std::string WriteCloud(const std::string& name, const std::vector<Eigen::Vector3f>& points,
                       const Eigen::Vector3d& offset, int size) {
  std::string text = "FIELDS x y z\nSIZE " + std::to_string(size) + " " + std::to_string(size) +
                     " " + std::to_string(size) + "\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
                     std::to_string(points.size()) + "\nHEIGHT 1\nDATA binary\n";
  for (const Eigen::Vector3f& p : points) {
    const Eigen::Vector3d q = offset + p.cast<double>();
    for (int k = 0; k < 3; ++k) {
      if (size == 4) {
        const float f = static_cast<float>(q[k]);
        text.append(reinterpret_cast<const char*>(&f), 4);
      } else {
        text.append(reinterpret_cast<const char*>(&q[k]), 8);
      }
    }
  }
  const std::string path = glossy::testing::TempPath(name).string();
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// Issue 17: the same 2 cm shift at the origin, 1 km and 10 km (UTM-like coordinates), from
// float32 and float64 files: recovered to the same precision and never degenerate. Before,
// 1 km gave "degenerate" and 10 km a translation 2.8 cm off.
TEST(Icp, AShiftIsRecoveredWhereverTheCloudsSit) {
  const std::vector<Eigen::Vector3f> surface = Surface();
  std::vector<Eigen::Vector3f> shifted;
  const Eigen::Vector3d shift(0.02, 0, 0);
  for (const auto& p : surface) shifted.push_back(p + shift.cast<float>());
  for (const double offset_m : {0.0, 1e3, 1e4}) {
    for (const int size : {4, 8}) {
      const Eigen::Vector3d offset(offset_m, 0.7 * offset_m, 0);
      const std::string tag =
          std::to_string(static_cast<int>(offset_m)) + "_" + std::to_string(size);
      const auto target = features::ReadPcd(WriteCloud("t" + tag + ".pcd", surface, offset, size));
      const auto source = features::ReadPcd(WriteCloud("s" + tag + ".pcd", shifted, offset, size));
      ASSERT_TRUE(target.ok() && source.ok());
      Target t(target->points, 0.12f);
      IcpOptions o;
      o.max_correspondence_m = 0.1f;
      const auto source_points = features::PointsRelativeTo(*source, target->origin);
      const Result<IcpResult> r = Align(source_points, t.tree, t.normals, Mat4::Identity(), o);
      ASSERT_TRUE(r.ok());
      EXPECT_TRUE(r->converged) << tag;
      EXPECT_FALSE(r->degenerate) << tag << ": eigenvalues " << r->eigenvalues.transpose();
      // In the files' coordinates, every source point must land on its target point.
      const Mat4 T = AbsoluteTransform(r->transform, target->origin);
      double worst = 0;
      for (const Eigen::Vector3f& p : {surface.front(), surface.back(), surface[820]}) {
        const Eigen::Vector3d s = offset + p.cast<double>() + shift;
        const Eigen::Vector3d moved = T.topLeftCorner<3, 3>() * s + T.topRightCorner<3, 1>();
        worst = std::max(worst, (moved - (s - shift)).norm());
      }
      EXPECT_LT(worst, 2e-4) << tag << "\n" << T;
      std::printf("offset %6.0f m, F%d: largest point error %.3g m, %d iterations\n", offset_m,
                  size, worst, r->iterations);
    }
  }
}

// Without centring (float points passed as they are): at 1 km the rotation about the frame's
// origin used to make an identical cloud look degenerate.
TEST(Icp, AnIdenticalCloudAtOneKilometreIsNotDegenerate) {
  std::vector<Eigen::Vector3f> far;
  for (const auto& p : Surface()) far.push_back(p + Eigen::Vector3f(1000, 700, 0));
  Target target(far, 0.12f);
  for (auto method : {IcpOptions::Method::kPointToPoint, IcpOptions::Method::kPointToPlane}) {
    IcpOptions o;
    o.method = method;
    const Result<IcpResult> r = Align(far, target.tree, target.normals, Mat4::Identity(), o);
    ASSERT_TRUE(r.ok());
    EXPECT_FALSE(r->degenerate) << r->eigenvalues.transpose();
    EXPECT_TRUE(r->converged);
    EXPECT_LT((r->transform - Mat4::Identity()).norm(), 1e-6);
    EXPECT_NEAR(r->centre.x(), 1000.975, 1e-3);
  }
}

TEST(Icp, OptionsAreRangeCheckedNamingTheField) {
  const std::vector<Eigen::Vector3f> surface = Surface();
  Target target(surface);
  IcpOptions o;
  o.max_correspondence_m = std::numeric_limits<float>::infinity();
  const Result<IcpResult> r = Align(surface, target.tree, {}, Mat4::Identity(), o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "icp: max_correspondence_m must be in (0, 1e4] m, not inf");
  o = IcpOptions();
  o.max_iterations = 0;
  EXPECT_EQ(Validate(o).message(), "icp: max_iterations must be in [1, 1000000], not 0");
  o = IcpOptions();
  o.trim_fraction = std::nan("");
  EXPECT_EQ(Validate(o).message(), "icp: trim_fraction must be in (0, 1], not nan");
  o = IcpOptions();
  o.transformation_epsilon = -1;
  EXPECT_FALSE(Validate(o).ok());
  o = IcpOptions();
  o.min_correspondences = 2;
  EXPECT_FALSE(Validate(o).ok());
  o = IcpOptions();
  o.solve_xyh = true;  // point-to-point solves all six in closed form
  EXPECT_EQ(Validate(o).message(), "icp: solve_xyh must be false for point-to-point, not 1");
  o.method = IcpOptions::Method::kPointToPlane;
  EXPECT_TRUE(Validate(o).ok());
  o.up = Eigen::Vector3d(0, 0, 2);
  EXPECT_EQ(Validate(o).message(), "icp: up must be a unit vector (its norm), not 2");
  Mat4 bad = Mat4::Identity();
  bad(0, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(Align(surface, target.tree, {}, bad, IcpOptions()).ok());
}

}  // namespace
}  // namespace glossy::registration
