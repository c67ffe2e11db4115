// SPDX-License-Identifier: MIT
#include "firmware_app/evaluation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "features/point_cloud_io.hpp"
#include "geometry/projections.hpp"
#include "temp_path.hpp"

namespace glossy::firmware_app {
namespace {

using glossy::testing::TempPath;

std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

geometry::Pose3 PoseOf(double x, double y, double z, double roll, double pitch, double yaw) {
  return {geometry::FromEulerZYX(roll, pitch, yaw), geometry::Vec3(x, y, z)};
}

std::vector<Eigen::Vector3f> RandomCloud(std::mt19937& rng, std::size_t n, float half) {
  std::uniform_real_distribution<float> u(-half, half);
  std::vector<Eigen::Vector3f> c(n);
  for (Eigen::Vector3f& p : c) p = Eigen::Vector3f(u(rng), u(rng), u(rng));
  return c;
}

// ---------------------------------------------------------------- atomic writes

TEST(Evaluation, WriteFileAtomicallyWritesReplacesAndLeavesNoTmp) {
  const std::filesystem::path p = TempPath("atomic.txt");
  ASSERT_TRUE(WriteFileAtomically(p.string(), "first\n").ok());
  EXPECT_EQ(ReadAll(p), "first\n");
  ASSERT_TRUE(WriteFileAtomically(p.string(), std::string_view("sec\0nd", 6)).ok());
  EXPECT_EQ(ReadAll(p), std::string("sec\0nd", 6));
  EXPECT_FALSE(std::filesystem::exists(p.string() + ".tmp"));
  ASSERT_TRUE(WriteFileAtomically(p.string(), "").ok());
  EXPECT_EQ(std::filesystem::file_size(p), 0U);
}

TEST(Evaluation, FailedWritesNameThePathAndLeaveNoTmp) {
  // The directory does not exist: the temporary file cannot be created.
  const std::string missing = (TempPath("no_such_dir") / "out.csv").string();
  Status s = WriteFileAtomically(missing, "x");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), ErrorCode::kIoError);
  EXPECT_NE(s.message().find(missing), std::string_view::npos) << s.c_str();
  EXPECT_NE(s.message().find("No such file or directory"), std::string_view::npos) << s.c_str();
  EXPECT_FALSE(std::filesystem::exists(missing + ".tmp"));
  EXPECT_FALSE(std::filesystem::exists(missing));
  // The target is a non-empty directory: the temporary file is written, the rename fails, and
  // the temporary file is removed again.
  const std::filesystem::path dir = TempPath("a_directory");
  std::filesystem::create_directories(dir / "inside");
  s = WriteFileAtomically(dir.string(), "x");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(dir.string()), std::string_view::npos) << s.c_str();
  EXPECT_NE(s.message().find("rename"), std::string_view::npos) << s.c_str();
  EXPECT_FALSE(std::filesystem::exists(dir.string() + ".tmp"));
  EXPECT_TRUE(std::filesystem::is_directory(dir / "inside"));
  // The writers report the same errors.
  const geometry::Pose3 identity;
  const StampedPose one{1, identity};
  s = WriteTum(missing, std::span<const StampedPose>(&one, 1));
  EXPECT_NE(s.message().find(missing), std::string_view::npos) << s.c_str();
  const Eigen::Vector3f point(1, 2, 3);
  s = WritePointsPly(missing, std::span<const Eigen::Vector3f>(&point, 1));
  EXPECT_NE(s.message().find(missing), std::string_view::npos) << s.c_str();
  EXPECT_FALSE(std::filesystem::exists(missing + ".tmp"));
}

// ---------------------------------------------------------------- TUM

TEST(Evaluation, TumReadsBackWithStampsPositionsAndQuaternions) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<StampedPose> poses;
  poses.push_back({0, geometry::Pose3::Identity()});
  poses.push_back({1, PoseOf(1, 2, 3, 0, 0, 0)});
  poses.push_back({-2500001, PoseOf(0, 0, 0, 0, 0, std::numbers::pi)});  // yaw π: w = 0
  poses.push_back({1700000000123456, PoseOf(1234.5678, -0.000123, 2.5, 0.1, -0.2, 3.0)});
  for (int i = 0; i < 50; ++i) {
    poses.push_back({i * 100000 + 7, PoseOf(10 * u(rng), 10 * u(rng), 3 * u(rng), 3 * u(rng),
                                            1.5 * u(rng), 3.14 * u(rng))});
  }
  const std::filesystem::path p = TempPath("traj.tum");
  ASSERT_TRUE(WriteTum(p.string(), poses).ok());
  std::istringstream in(ReadAll(p));
  std::string line;
  std::size_t k = 0;
  while (std::getline(in, line)) {
    ASSERT_LT(k, poses.size());
    // The stamp: seconds with exactly 6 decimals, so it gives back the microseconds.
    const std::size_t space = line.find(' ');
    ASSERT_NE(space, std::string::npos) << line;
    const std::string stamp = line.substr(0, space);
    const std::size_t dot = stamp.find('.');
    ASSERT_NE(dot, std::string::npos) << line;
    EXPECT_EQ(stamp.size() - dot - 1, 6U) << line;
    const bool negative = stamp[0] == '-';
    const long long whole = std::stoll(stamp.substr(negative ? 1 : 0, dot - (negative ? 1 : 0)));
    const long long micro = std::stoll(stamp.substr(dot + 1));
    const long long us = (negative ? -1 : 1) * (whole * 1000000 + micro);
    EXPECT_EQ(us, poses[k].stamp_us) << line;
    std::istringstream fields(line.substr(space + 1));
    double v[7];
    for (double& x : v) ASSERT_TRUE(static_cast<bool>(fields >> x)) << line;
    std::string rest;
    EXPECT_FALSE(static_cast<bool>(fields >> rest)) << line;
    const geometry::Pose3& want = poses[k].pose;
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(v[a], want.t[a], 1e-8 * std::max(1.0, std::fabs(want.t[a]))) << line;
    EXPECT_GE(v[6], 0.0) << line;
    const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    EXPECT_NEAR(q.norm(), 1.0, 1e-8) << line;
    const geometry::Pose3 back = geometry::Pose3::FromQuaternion(q, geometry::Vec3::Zero());
    EXPECT_LT((back.R - want.R).cwiseAbs().maxCoeff(), 1e-8) << line;
    ++k;
  }
  EXPECT_EQ(k, poses.size());
  EXPECT_EQ(ReadAll(p).substr(0, 9), "0.000000 ");
  EXPECT_NE(ReadAll(p).find("\n-2.500001 "), std::string::npos);
  EXPECT_NE(ReadAll(p).find("\n1700000000.123456 1234.5678 -0.000123 2.5 "), std::string::npos);
}

TEST(Evaluation, TumRefusesANonFinitePose) {
  std::vector<StampedPose> poses(3);
  poses[1].pose.t.x() = std::nan("");
  const std::filesystem::path p = TempPath("bad.tum");
  const Status s = WriteTum(p.string(), poses);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("pose 1 is not finite"), std::string_view::npos) << s.c_str();
  EXPECT_FALSE(std::filesystem::exists(p));
}

// ---------------------------------------------------------------- PLY

TEST(Evaluation, PlyReadsBackThroughThePointCloudReader) {
  std::mt19937 rng(11);
  std::vector<Eigen::Vector3f> points = RandomCloud(rng, 1000, 5.0F);
  points.emplace_back(0.1F, -0.2F, 3.25F);
  points.emplace_back(-1e-7F, 63.5F, -63.0F);
  const std::filesystem::path p = TempPath("cloud.ply");
  ASSERT_TRUE(WritePointsPly(p.string(), points).ok());
  const std::string bytes = ReadAll(p);
  EXPECT_EQ(bytes.rfind("ply\nformat binary_little_endian 1.0\nelement vertex 1002\n", 0), 0U);
  Result<features::PointCloud> back = features::ReadPointCloud(p.string());
  ASSERT_TRUE(back.ok()) << back.status().c_str();
  EXPECT_EQ(back->origin, Eigen::Vector3d::Zero());
  ASSERT_EQ(back->points.size(), points.size());
  for (std::size_t i = 0; i < points.size(); ++i) ASSERT_EQ(back->points[i], points[i]) << i;
  // Exactly the header and 12 bytes a point.
  const std::size_t header = bytes.find("end_header\n") + 11;
  EXPECT_EQ(bytes.size(), header + 12 * points.size());

  points.emplace_back(0.0F, std::numeric_limits<float>::infinity(), 0.0F);
  const Status s = WritePointsPly(TempPath("inf.ply").string(), points);
  EXPECT_NE(s.message().find("point 1002 is not finite"), std::string_view::npos) << s.c_str();
}

// ---------------------------------------------------------------- cloud to cloud

TEST(Evaluation, CloudToCloudMatchesBruteForceOnRandomClouds) {
  std::mt19937 rng(5);
  for (const auto& [ne, nt] :
       std::vector<std::pair<std::size_t, std::size_t>>{{1, 1}, {7, 3}, {500, 2000}, {3000, 40}}) {
    const std::vector<Eigen::Vector3f> truth = RandomCloud(rng, nt, 3.0F);
    std::vector<Eigen::Vector3f> est = RandomCloud(rng, ne, 3.5F);
    // Some estimated points exactly on truth points (distance 0).
    for (std::size_t i = 0; i < std::min(ne, nt) / 4; ++i) est[i] = truth[i * 2 % nt];
    std::vector<double> d(ne);
    for (std::size_t i = 0; i < ne; ++i) {
      double best = INFINITY;
      for (const Eigen::Vector3f& t : truth)
        best = std::min(best, (est[i].cast<double>() - t.cast<double>()).norm());
      d[i] = best;
    }
    double mean = 0;
    for (double x : d) mean += x;
    mean /= static_cast<double>(ne);
    std::sort(d.begin(), d.end());
    const double median = ne % 2 == 1 ? d[ne / 2] : 0.5 * (d[ne / 2 - 1] + d[ne / 2]);
    const auto k95 = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(ne))) - 1;
    Result<CloudError> e = CloudToCloud(est, truth);
    ASSERT_TRUE(e.ok()) << e.status().c_str();
    EXPECT_EQ(e->points, ne);
    EXPECT_NEAR(e->mean_m, mean, 1e-6) << ne << " " << nt;
    EXPECT_NEAR(e->median_m, median, 1e-6);
    EXPECT_NEAR(e->p95_m, d[k95], 1e-6);
    EXPECT_NEAR(e->max_m, d.back(), 1e-6);
  }
}

TEST(Evaluation, MedianAndP95FollowTheirDefinitions) {
  // One truth point at the origin; estimated points at distances 1 … n along x, shuffled.
  const std::vector<Eigen::Vector3f> truth{Eigen::Vector3f::Zero()};
  std::mt19937 rng(2);
  struct Case {
    std::size_t n;
    double median, p95;
  };
  // p95 = d at index ceil(0.95 n) − 1 of the sorted distances, i.e. the value ceil(0.95 n).
  for (const Case& c : {Case{1, 1, 1}, Case{2, 1.5, 2}, Case{19, 10, 19}, Case{20, 10.5, 19},
                        Case{21, 11, 20}, Case{100, 50.5, 95}, Case{101, 51, 96}}) {
    std::vector<Eigen::Vector3f> est;
    for (std::size_t i = 1; i <= c.n; ++i) est.emplace_back(static_cast<float>(i), 0.0F, 0.0F);
    std::shuffle(est.begin(), est.end(), rng);
    Result<CloudError> e = CloudToCloud(est, truth);
    ASSERT_TRUE(e.ok());
    EXPECT_DOUBLE_EQ(e->median_m, c.median) << c.n;
    EXPECT_DOUBLE_EQ(e->p95_m, c.p95) << c.n;
    EXPECT_DOUBLE_EQ(e->max_m, static_cast<double>(c.n)) << c.n;
    EXPECT_DOUBLE_EQ(e->mean_m, 0.5 * static_cast<double>(c.n + 1)) << c.n;
  }
}

TEST(Evaluation, CloudToCloudOfEmptyClouds) {
  const std::vector<Eigen::Vector3f> some{Eigen::Vector3f(1, 2, 3)};
  Result<CloudError> e = CloudToCloud({}, some);
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->points, 0U);
  EXPECT_EQ(e->mean_m, 0.0);
  e = CloudToCloud(some, {});
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("empty ground-truth cloud"), std::string_view::npos);
}

// ---------------------------------------------------------------- ATE and loop closures

TEST(Evaluation, AteRmseMatchesByIndexOverTheShorterTrajectory) {
  std::vector<StampedPose> truth, est;
  for (int i = 0; i < 4; ++i) {
    truth.push_back({i, PoseOf(i, 0, 1, 0, 0, 0)});
    est.push_back({i, PoseOf(i, 0, 1, 0.1, 0, 0.5)});  // orientation errors do not count
  }
  EXPECT_EQ(AteRmse(est, truth), 0.0);
  est[1].pose.t += geometry::Vec3(3, 0, 0);   // error 3
  est[2].pose.t += geometry::Vec3(0, 0, -4);  // error 4
  EXPECT_NEAR(AteRmse(est, truth), std::sqrt((9.0 + 16.0) / 4.0), 1e-12);
  // Extra poses of either trajectory are ignored.
  est.push_back({9, PoseOf(100, 100, 100, 0, 0, 0)});
  EXPECT_NEAR(AteRmse(est, truth), std::sqrt(25.0 / 4.0), 1e-12);
  EXPECT_NEAR(AteRmse(std::span(est).first(2), truth), std::sqrt(9.0 / 2.0), 1e-12);
  EXPECT_EQ(AteRmse({}, truth), 0.0);
}

TEST(Evaluation, LoopClosureCheckAgainstAnalyticXyh) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  // a at (1, 2) heading 90° (east); b at (1, 5), heading 100°, other depth and attitude: in a's
  // heading frame b is 3 m ahead, 0 m to the side, turned by +10°.
  const geometry::Pose3 a = PoseOf(1, 2, 1.0, 0.01, -0.02, 90 * kDeg);
  const geometry::Pose3 b = PoseOf(1, 5, 2.0, -0.03, 0.02, 100 * kDeg);
  const geometry::Vec3 truth = geometry::RelativeXYH(a, b);
  ASSERT_NEAR(truth.x(), 3.0, 1e-12);
  ASSERT_NEAR(truth.y(), 0.0, 1e-12);
  ASSERT_NEAR(truth.z(), 10 * kDeg, 1e-12);

  LoopCheck c = CheckLoopClosure(Eigen::Vector3d(3.0, 0.0, 10 * kDeg), a, b);
  EXPECT_NEAR(c.xy_error_m, 0.0, 1e-12);
  EXPECT_NEAR(c.yaw_error_rad, 0.0, 1e-12);
  EXPECT_TRUE(c.correct);
  // 3-4-5: 0.03 m ahead and 0.04 m to the side is 0.05 m; 1° off.
  c = CheckLoopClosure(Eigen::Vector3d(3.03, 0.04, 11 * kDeg), a, b);
  EXPECT_NEAR(c.xy_error_m, 0.05, 1e-12);
  EXPECT_NEAR(c.yaw_error_rad, 1 * kDeg, 1e-12);
  EXPECT_TRUE(c.correct);
  // Too far (0.15 m) or turned too much (3°), each on its own.
  c = CheckLoopClosure(Eigen::Vector3d(3.09, 0.12, 10 * kDeg), a, b);
  EXPECT_NEAR(c.xy_error_m, 0.15, 1e-12);
  EXPECT_FALSE(c.correct);
  c = CheckLoopClosure(Eigen::Vector3d(3.0, 0.0, 13 * kDeg), a, b);
  EXPECT_NEAR(c.yaw_error_rad, 3 * kDeg, 1e-12);
  EXPECT_FALSE(c.correct);
  // Limits given: the same measurement passes wider ones.
  EXPECT_TRUE(
      CheckLoopClosure(Eigen::Vector3d(3.09, 0.12, 13 * kDeg), a, b, 0.2, 4 * kDeg).correct);

  // The yaw error is wrapped: headings either side of ±180°.
  const geometry::Pose3 c0 = PoseOf(0, 0, 1, 0, 0, 179 * kDeg);
  // c1 is 1 m south of c0 (which heads 179°, almost south): about 1 m ahead, turned by +2°.
  const geometry::Pose3 c1 = PoseOf(-1, 0, 1, 0, 0, -179 * kDeg);
  const geometry::Vec3 t2 = geometry::RelativeXYH(c0, c1);
  ASSERT_NEAR(t2.x(), -std::cos(179 * kDeg), 1e-12);
  ASSERT_NEAR(t2.y(), std::sin(179 * kDeg), 1e-12);
  ASSERT_NEAR(t2.z(), 2 * kDeg, 1e-12);
  c = CheckLoopClosure(Eigen::Vector3d(t2.x(), t2.y(), 2 * kDeg - 2 * std::numbers::pi), c0, c1);
  EXPECT_NEAR(c.yaw_error_rad, 0.0, 1e-9);
  EXPECT_NEAR(c.xy_error_m, 0.0, 1e-9);
  EXPECT_TRUE(c.correct);
  c = CheckLoopClosure(Eigen::Vector3d(t2.x(), t2.y(), -179 * kDeg), c0, c1);  // 181° = 179° off
  EXPECT_NEAR(c.yaw_error_rad, 179 * kDeg, 1e-9);
  EXPECT_FALSE(c.correct);
}

// A partial closure is judged in what it measures: the error along Γ's held direction (variance
// ≥ 1) is removed, the rest judged as a full closure is.
TEST(Evaluation, APartialLoopClosureIsJudgedInTheDirectionsItMeasures) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  const geometry::Pose3 a = PoseOf(1, 2, 1.0, 0.01, -0.02, 90 * kDeg);
  const geometry::Pose3 b = PoseOf(1, 5, 2.0, -0.03, 0.02, 100 * kDeg);  // (3, 0, 10°) from a
  // Held along a's y (a wall ahead of it): a 0.5 m error in y does not count, one in x does.
  Eigen::Matrix3d gamma = Eigen::Vector3d(1e-4, 100.0, 3e-6).asDiagonal();
  const Eigen::Vector3d off_y(3.0, 0.5, 10.5 * kDeg), off_x(3.15, 0.5, 10 * kDeg);
  EXPECT_FALSE(CheckLoopClosure(off_y, a, b).correct);
  LoopCheck c = CheckPartialLoopClosure(off_y, gamma, a, b);
  EXPECT_NEAR(c.xy_error_m, 0.0, 1e-12);
  EXPECT_NEAR(c.yaw_error_rad, 0.5 * kDeg, 1e-12);
  EXPECT_TRUE(c.correct);
  c = CheckPartialLoopClosure(off_x, gamma, a, b);
  EXPECT_NEAR(c.xy_error_m, 0.15, 1e-12);
  EXPECT_FALSE(c.correct);
  // Held along the diagonal of x and y: only the error across it counts.
  const Eigen::Vector3d d = Eigen::Vector3d(1, 1, 0).normalized();
  gamma = 100.0 * d * d.transpose() + 1e-4 * Eigen::Matrix3d::Identity();
  c = CheckPartialLoopClosure(Eigen::Vector3d(3.3, 0.3, 10 * kDeg), gamma, a, b);
  EXPECT_NEAR(c.xy_error_m, 0.0, 1e-9);
  EXPECT_TRUE(c.correct);
  c = CheckPartialLoopClosure(Eigen::Vector3d(3.1, -0.1, 10 * kDeg), gamma, a, b);
  EXPECT_NEAR(c.xy_error_m, std::sqrt(0.02), 1e-9);
  EXPECT_FALSE(c.correct);
}

}  // namespace
}  // namespace glossy::firmware_app
