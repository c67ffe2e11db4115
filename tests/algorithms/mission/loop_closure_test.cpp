// SPDX-License-Identifier: MIT
#include "mission/loop_closure.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "features/cloud_bundle.hpp"
#include "geometry/projections.hpp"
#include "hal/sim/world.hpp"
#include "no_allocation.hpp"

namespace glossy::mission {
namespace {

using geometry::FromEulerZYX;
using geometry::Pose3;
using slam::Mat3;
using slam::Vec3;
using Vec6 = Eigen::Matrix<double, 6, 1>;

constexpr double kDeg = M_PI / 180.0;

// The default configuration (tests/support/sim_support.hpp needs the replay library, which this
// binary does not link).
config::Config DefaultConfig() {
  const config::LoadResult r = config::LoadConfig(config::LoadOptions{});
  EXPECT_TRUE(r.ok()) << r.Message();
  return r.ok() ? *r.config : config::Config{};
}

// The paper's tank (config/worlds/tank.json).
const hal::sim::World& TankWorld() {
  static const hal::sim::World world = [] {
    hal::sim::World w;
    const Status s =
        hal::sim::LoadWorld(std::string(GLOSSY_SOURCE_DIR) + "/config/worlds/tank.json", w);
    EXPECT_TRUE(s.ok()) << s.c_str();
    return w;
  }();
  return world;
}

// A submap as the front end would build it: points in the base frame (the first scan's pose).
struct TestSubmap {
  Pose3 base;
  std::vector<Eigen::Vector3f> points;
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();
};

// Ray-casts the tank with a profiling sonar (96 beams over 29° in the vertical plane, mounted
// 0.5 m forward and 0.2 m down, pitched 15° down, 8 m range, σ_r = 1 cm) while the vehicle
// hovers at `base` and yaws through `sweep_deg` over `scans` scans.
TestSubmap TankSubmap(const Pose3& base, double sweep_deg, int scans, unsigned seed) {
  const hal::sim::World& world = TankWorld();
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.01);
  const Pose3 mount{FromEulerZYX(0, -15 * kDeg, 0), Vec3(0.5, 0, 0.2)};
  TestSubmap s;
  s.base = base;
  Vec3 view = Vec3::Zero();
  for (int k = 0; k < scans; ++k) {
    const double yaw = sweep_deg * kDeg * k / std::max(1, scans - 1);
    const Pose3 rel{FromEulerZYX(0, 0, yaw), Vec3::Zero()};  // scan pose in the base frame
    const Pose3 sonar_in_base = rel * mount;
    const Pose3 sonar_world = base * sonar_in_base;
    view += sonar_in_base.t;
    for (int i = 0; i < 96; ++i) {
      const double a = -14.5 * kDeg + 29.0 * kDeg * i / 95.0;
      const Vec3 d_sonar(std::cos(a), 0, std::sin(a));
      hal::sim::RayHit hit;
      if (!world.Cast(sonar_world.t, sonar_world.R * d_sonar, 8.0, hit)) continue;
      const double range = hit.distance_m + noise(rng);
      s.points.push_back(sonar_in_base.Transform(range * d_sonar).cast<float>());
    }
  }
  s.viewpoint = (view / scans).cast<float>();
  return s;
}

SubmapCloud CloudOf(const TestSubmap& s) { return {s.points, s.viewpoint, {}, 0}; }

// A pose graph and solver sized for a test, with its own arena.
struct Graph {
  explicit Graph(std::size_t vars, std::size_t factors = 64) {
    slam::PoseGraphSolver::Capacities cap{vars, factors, vars * vars + 16};
    memory.resize(slam::PoseGraph::RequiredBytes(vars, factors) +
                  slam::PoseGraphSolver::RequiredBytes(cap));
    arena.Init(memory);
    EXPECT_TRUE(graph.Init(arena, vars, factors).ok());
    EXPECT_TRUE(solver.Init(arena, cap).ok());
  }
  std::vector<std::byte> memory;
  alloc::Arena arena;
  slam::PoseGraph graph;
  slam::PoseGraphSolver solver;
};

// The default odometry noise of the configuration (Ψ, Φ of Table III).
const Vec3 kPsi(4.14e-3, 4.14e-3, 2.7e-5);
const Vec3 kPhi(1e-5, 1e-8, 1e-8);

// Builds the graph of `truth` poses: a tight prior on x_0, XYH odometry between consecutive
// poses with the true relative XYH plus `bias[i]` (for the edge into pose i), and the true ZPR.
// Each pose starts at its dead-reckoned value; one solver update.
void BuildChain(Graph& g, const std::vector<Pose3>& truth, const std::vector<Vec3>& bias,
                const Vec3& psi = kPsi) {
  Vec6 prior_var;
  prior_var << 1e-6, 1e-6, 1e-6, 1e-8, 1e-8, 1e-8;
  Pose3 dr = truth[0];
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (i > 0) {
      const Vec3 u = geometry::RelativeXYH(truth[i - 1], truth[i]) + bias[i];
      // Dead reckoning: the previous estimate moved by the measured XYH, true ZPR.
      const double yaw = geometry::ToEulerZYX(dr.R).yaw_rad;
      const geometry::EulerZYX e = geometry::ToEulerZYX(truth[i].R);
      const Vec3 t(dr.t.x() + std::cos(yaw) * u.x() - std::sin(yaw) * u.y(),
                   dr.t.y() + std::sin(yaw) * u.x() + std::cos(yaw) * u.y(), truth[i].t.z());
      dr = Pose3{FromEulerZYX(e.roll_rad, e.pitch_rad, yaw + u.z()), t};
    }
    ASSERT_TRUE(g.graph.AddVariable(dr).ok());
    const auto v = static_cast<std::uint32_t>(i);
    if (i == 0) {
      ASSERT_TRUE(g.graph.AddFactor(*slam::MakePrior(0, truth[0], prior_var)).ok());
    } else {
      ASSERT_TRUE(g.graph
                      .AddFactor(*slam::MakeOdometryXYH(
                          v - 1, v, geometry::RelativeXYH(truth[i - 1], truth[i]) + bias[i], psi))
                      .ok());
    }
    ASSERT_TRUE(
        g.graph.AddFactor(*slam::MakeAbsoluteZPR(v, geometry::AbsoluteZPR(truth[i]), kPhi)).ok());
  }
  const Result<slam::UpdateSummary> u = g.solver.Update(g.graph, {});
  ASSERT_TRUE(u.ok()) << u.status().message();
}

// A loop closer with its own arena.
struct Closer {
  Closer(const LoopClosureOptions& o, std::size_t max_points, std::size_t max_submaps)
      : memory(LoopCloser::RequiredBytes(o, max_points, max_submaps)), arena(memory) {
    const Status s = closer.Init(arena, o, max_points, max_submaps);
    EXPECT_TRUE(s.ok()) << s.message();
  }
  std::vector<std::byte> memory;
  alloc::Arena arena;
  LoopCloser closer;
};

LoopClosureOptions DefaultOptions() { return LoopClosureOptionsFromConfig(DefaultConfig()); }

Pose3 Pose6(double x, double y, double z, double roll_deg, double pitch_deg, double yaw_deg) {
  return {FromEulerZYX(roll_deg * kDeg, pitch_deg * kDeg, yaw_deg * kDeg), Vec3(x, y, z)};
}

// The submaps of the tests, ray-cast once. A and B see the piling and the wall from nearby
// poses (B 0.57 m from A, turned 15°), F lies between them, D looks to the left of B (partial
// overlap) and C the other way (no overlap).
const TestSubmap& SubmapA() {
  static const TestSubmap s = TankSubmap(Pose6(-1.0, -0.5, 1.5, 1.0, 2.0, 0), 90, 100, 1);
  return s;
}
const TestSubmap& SubmapB() {
  static const TestSubmap s = TankSubmap(Pose6(-0.6, -0.9, 1.6, -1.5, 1.0, 15), 90, 100, 2);
  return s;
}
const TestSubmap& SubmapF() {
  static const TestSubmap s = TankSubmap(Pose6(-0.8, -0.7, 1.5, 0, 0, 10), 90, 100, 3);
  return s;
}
const TestSubmap& SubmapC() {
  static const TestSubmap s = TankSubmap(Pose6(0.5, 0.5, 1.5, 0, 0, 180), 90, 100, 4);
  return s;
}
const TestSubmap& SubmapD() {
  static const TestSubmap s = TankSubmap(Pose6(-0.6, -0.9, 1.5, 0, 0, 60), 90, 100, 5);
  return s;
}

// A plane seen from `base` on a 5 cm grid with σ = 5 mm across it, offset by `shift` along the
// grid (so that two submaps do not share points): a 4 m × 4 m floor at world z = 3 m, or a vertical
// wall at world x = 2 m (4 m along y, 2.5 m high), which fixes x and heading and leaves the slide
// along it (y) free.
TestSubmap PlaneSubmap(const Pose3& base, double shift, unsigned seed, bool wall) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.005);
  TestSubmap s;
  s.base = base;
  for (int i = 0; i <= 80; ++i) {
    for (int j = 0; j <= (wall ? 50 : 80); ++j) {
      const Vec3 w = wall
                         ? Vec3(2.0 + noise(rng), -2.0 + 0.05 * i + shift, 0.5 + 0.05 * j)
                         : Vec3(-1.5 + 0.05 * i + shift, -2.0 + 0.05 * j + shift, 3.0 + noise(rng));
      s.points.push_back(base.Inverse().Transform(w).cast<float>());
    }
  }
  return s;
}
TestSubmap FloorSubmap(const Pose3& base, double shift, unsigned seed) {
  return PlaneSubmap(base, shift, seed, false);
}
TestSubmap WallSubmap(const Pose3& base, double shift, unsigned seed) {
  return PlaneSubmap(base, shift, seed, true);
}

// An arc of a vertical cylinder (axis at world (−0.5, 0.3), radius 3.2 m, from −50° to +40°,
// 0.5–3 m high, 5 cm spacing, σ = 5 mm radially): it fixes x and y and leaves the turn about
// its axis free, a motion that mixes heading and translation in any base frame off the axis.
TestSubmap ArcSubmap(const Pose3& base, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.005);
  TestSubmap s;
  s.base = base;
  const double r = 3.2;
  for (double a = -50 * kDeg; a <= 40 * kDeg; a += 0.05 / r) {
    for (int j = 0; j <= 50; ++j) {
      const double rr = r + noise(rng);
      const Vec3 w(-0.5 + rr * std::cos(a), 0.3 + rr * std::sin(a), 0.5 + 0.05 * j);
      s.points.push_back(base.Inverse().Transform(w).cast<float>());
    }
  }
  return s;
}

constexpr std::size_t kMaxPoints = 9600;

// The attempts Close reports, in storage that does not allocate.
struct Attempts {
  std::array<LoopAttempt, 8> list{};
  std::size_t count = 0;
  void Add(const LoopAttempt& a) {
    if (count < list.size()) list[count++] = a;
  }
};

// Registers every submap with the closer, then closes the last one.
Result<std::size_t> CloseLast(LoopCloser& closer, const std::vector<const TestSubmap*>& maps,
                              Graph& g, Attempts& out) {
  std::vector<SubmapCloud> clouds;
  for (const TestSubmap* m : maps) clouds.push_back(CloudOf(*m));
  for (std::size_t i = 0; i < maps.size(); ++i) {
    const Status s = closer.AddSubmap(static_cast<std::uint32_t>(i), clouds[i]);
    if (!s.ok()) return s;
  }
  return closer.Close(static_cast<std::uint32_t>(maps.size() - 1), clouds, g.graph, g.solver,
                      [&out](const LoopAttempt& a) { out.Add(a); });
}

std::vector<Pose3> Bases(const std::vector<const TestSubmap*>& maps) {
  std::vector<Pose3> out;
  for (const TestSubmap* m : maps) out.push_back(m->base);
  return out;
}

// The odometry biases of the standard chain: 5 cm / 3 cm / 0.3° per edge, so that the
// prediction of the last pose is ≈ 12 cm and 0.6° off.
std::vector<Vec3> ChainBias(std::size_t n) {
  std::vector<Vec3> b(n, Vec3(0.06, -0.04, 0.3 * kDeg));
  b[0].setZero();
  return b;
}

std::size_t Reason(const LoopClosureStats& s, LoopRejection r) {
  return s.by_reason[static_cast<std::size_t>(r)];
}

TEST(LoopClosure, OptionsComeFromTheConfiguration) {
  const config::Config c = DefaultConfig();
  const LoopClosureOptions o = LoopClosureOptionsFromConfig(c);
  EXPECT_EQ(o.max_candidates, c.loop_closure.max_candidates);
  EXPECT_EQ(o.min_predicted_overlap, c.loop_closure.min_predicted_overlap);
  EXPECT_EQ(o.mahalanobis_gate, c.loop_closure.mahalanobis_gate);
  EXPECT_EQ(o.icp.method, registration::IcpOptions::Method::kPointToPlane);
  EXPECT_FLOAT_EQ(o.icp.max_correspondence_m,
                  static_cast<float>(c.loop_closure.icp_max_correspondence_m));
  EXPECT_EQ(static_cast<std::uint64_t>(o.icp.max_iterations), c.loop_closure.icp_max_iterations);
  EXPECT_EQ(o.icp.degeneracy_ratio, c.loop_closure.degeneracy_ratio);
  EXPECT_EQ(o.min_inliers, c.loop_closure.min_inliers);
  EXPECT_EQ(o.min_inlier_ratio, c.loop_closure.min_inlier_ratio);
  EXPECT_EQ(o.max_rmse_m, c.loop_closure.max_rmse_m);
  EXPECT_EQ(o.consistency_gate, c.loop_closure.consistency_gate);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(o.covariance_floor_xyh[i], c.loop_closure.covariance_floor_xyh[i]);
  }
  EXPECT_FLOAT_EQ(o.normal_radius_m, static_cast<float>(c.loop_closure.normal_radius_m));
  EXPECT_EQ(o.max_loop_closures, c.capacities.max_loop_closures);
  EXPECT_TRUE(registration::Validate(o.icp).ok());
}

TEST(LoopClosure, RejectionNames) {
  const char* names[] = {"accepted",    "overlap", "mahalanobis",  "not_converged", "degenerate",
                         "few_inliers", "rmse",    "inconsistent", "capacity"};
  for (int i = 0; i < kLoopRejectionCount; ++i) {
    EXPECT_EQ(LoopRejectionName(static_cast<LoopRejection>(i)), names[i]);
  }
}

TEST(LoopClosure, InitAndAddSubmapRefuseBadArguments) {
  LoopClosureOptions o = DefaultOptions();
  {
    Closer c(o, 100, 4);
    const Eigen::Vector3f p[3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    EXPECT_EQ(c.closer.AddSubmap(1, {p, {}, {}, 0}).code(), ErrorCode::kInvalidArgument);  // order
    std::vector<Eigen::Vector3f> many(101, Eigen::Vector3f::Zero());
    EXPECT_EQ(c.closer.AddSubmap(0, {many, {}, {}, 0}).code(), ErrorCode::kCapacityExceeded);
    for (std::uint32_t i = 0; i < 4; ++i) EXPECT_TRUE(c.closer.AddSubmap(i, {p, {}, {}, 0}).ok());
    EXPECT_EQ(c.closer.AddSubmap(4, {p, {}, {}, 0}).code(), ErrorCode::kCapacityExceeded);
  }
  std::vector<std::byte> memory(LoopCloser::RequiredBytes(o, 100, 4));
  alloc::Arena arena(memory);
  LoopCloser closer;
  o.icp.method = registration::IcpOptions::Method::kPointToPoint;
  EXPECT_EQ(closer.Init(arena, o, 100, 4).code(), ErrorCode::kInvalidArgument);
  o = DefaultOptions();
  o.covariance_floor_xyh[2] = 0;
  EXPECT_EQ(closer.Init(arena, o, 100, 4).code(), ErrorCode::kInvalidArgument);
  o = DefaultOptions();
  EXPECT_EQ(closer.Init(arena, o, 0, 4).code(), ErrorCode::kInvalidArgument);
  EXPECT_TRUE(closer.Init(arena, o, 100, 4).ok());  // RequiredBytes is enough
  EXPECT_EQ(closer.Init(arena, o, 100, 4).code(), ErrorCode::kFailedPrecondition);  // twice
  // … and half of it is not.
  std::vector<std::byte> half(LoopCloser::RequiredBytes(o, 100, 4) / 2);
  alloc::Arena small(half);
  LoopCloser starved;
  EXPECT_EQ(starved.Init(small, o, 100, 4).code(), ErrorCode::kOutOfMemory);
}

// The tank loop: A (submap 0), F (1), B (2) with odometry biased by a known offset. B's only
// candidate is A (F is the previous submap); ICP recovers the true relative XYH.
TEST(LoopClosure, AcceptedClosureMeasuresTheTrueRelativePose) {
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapF(), &SubmapB()};
  Graph g(8);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  const Vec3 truth = geometry::RelativeXYH(SubmapA().base, SubmapB().base);
  const Vec3 before = geometry::RelativeXYH(g.graph.value(0), g.graph.value(2));
  ASSERT_GT((before - truth).head<2>().norm(), 0.1);  // the prediction is off by the bias

  Closer c(DefaultOptions(), kMaxPoints, 8);
  Attempts at;
  const std::size_t factors = g.graph.num_factors();
  const Result<std::size_t> added = CloseLast(c.closer, maps, g, at);
  ASSERT_TRUE(added.ok()) << added.status().message();
  ASSERT_EQ(at.count, 1u);
  const LoopAttempt& a = at.list[0];
  EXPECT_TRUE(a.accepted) << LoopRejectionName(a.reason) << " rmse " << a.rmse_m << " inliers "
                          << a.inlier_ratio << " chi2 " << a.consistency_chi2;
  EXPECT_EQ(*added, 1u);
  EXPECT_EQ(a.query, 2u);
  EXPECT_EQ(a.candidate, 0u);
  EXPECT_EQ(a.reason, LoopRejection::kNone);
  EXPECT_TRUE(a.converged);
  EXPECT_GE(a.predicted_overlap, 0.3);
  EXPECT_NEAR((a.predicted_xyh - before).norm(), 0.0, 1e-12);
  EXPECT_NEAR(a.measured_xyh.x(), truth.x(), 0.03);
  EXPECT_NEAR(a.measured_xyh.y(), truth.y(), 0.03);
  EXPECT_NEAR(geometry::WrapAngle(a.measured_xyh.z() - truth.z()), 0.0, 0.5 * kDeg);
  EXPECT_LE(a.consistency_chi2, 11.34);
  EXPECT_LT(a.rmse_m, 0.03);
  // The factor: L(x_candidate, x_query) = RelativeXYH(x_0, x_2) with Γ.
  ASSERT_EQ(g.graph.num_factors(), factors + 1);
  const slam::Factor& f = g.graph.factor(factors);
  EXPECT_EQ(f.type, slam::FactorType::kLoopXYH);
  EXPECT_EQ(f.a, 0u);
  EXPECT_EQ(f.b, 2u);
  EXPECT_NEAR((f.measured - a.measured_xyh).norm(), 0.0, 1e-15);
  // Its residual at the true poses is the measurement error only.
  EXPECT_LT(slam::Residual(f, SubmapA().base, SubmapB().base).head<3>().norm(), 0.03);
  // Γ is never tighter than the floor (Γ − diag(floor) ⪰ 0).
  const Vec3 floor = DefaultOptions().covariance_floor_xyh;
  const Mat3 excess = a.covariance - Mat3(floor.asDiagonal());
  EXPECT_GE(Eigen::SelfAdjointEigenSolver<Mat3>(excess).eigenvalues().minCoeff(), -1e-15);
  // With the closure the estimate of x_2 moves to the truth.
  ASSERT_TRUE(g.solver.Update(g.graph, {}).ok());
  const Vec3 after = geometry::RelativeXYH(SubmapB().base, g.graph.value(2));
  EXPECT_LT(after.head<2>().norm(), 0.03);
  EXPECT_LT(std::abs(after.z()), 0.5 * kDeg);
  const LoopClosureStats& st = c.closer.Stats();
  EXPECT_EQ(st.candidates_considered, 1u);  // only A: F is the previous submap
  EXPECT_EQ(st.attempted, 1u);
  EXPECT_EQ(st.accepted, 1u);
  EXPECT_EQ(Reason(st, LoopRejection::kNone), 1u);
}

// An exact, noise-free case: the query's cloud is the candidate's, expressed in a frame moved
// by a known T (with pitch and roll in both base poses), so ICP must return T and the
// measurement is L(x_c, x_c T) exactly.
TEST(LoopClosure, MeasuredXyhIsTheAnalyticRelativePose) {
  const TestSubmap& a = SubmapA();
  const Pose3 T{FromEulerZYX(-2.0 * kDeg, 1.0 * kDeg, 12.0 * kDeg), Vec3(0.35, -0.25, 0.1)};
  TestSubmap q;
  q.base = a.base * T;
  for (const Eigen::Vector3f& p : a.points) {
    q.points.push_back(T.Inverse().Transform(p.cast<double>()).cast<float>());
  }
  q.viewpoint = T.Inverse().Transform(a.viewpoint.cast<double>()).cast<float>();
  const std::vector<const TestSubmap*> maps = {&a, &SubmapF(), &q};
  Graph g(8);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  Closer c(DefaultOptions(), kMaxPoints, 8);
  Attempts at;
  ASSERT_TRUE(CloseLast(c.closer, maps, g, at).ok());
  ASSERT_EQ(at.count, 1u);
  const Vec3 analytic = geometry::RelativeXYH(a.base, a.base * T);
  // By construction: x, y of T rotated by the yaw-only frame of a, and the yaw change.
  EXPECT_TRUE(at.list[0].accepted) << LoopRejectionName(at.list[0].reason);
  EXPECT_NEAR(at.list[0].measured_xyh.x(), analytic.x(), 2e-3);
  EXPECT_NEAR(at.list[0].measured_xyh.y(), analytic.y(), 2e-3);
  EXPECT_NEAR(at.list[0].measured_xyh.z(), analytic.z(), 0.02 * kDeg);
  EXPECT_LT(at.list[0].rmse_m, 1e-3);
}

TEST(LoopClosure, PreviousSubmapIsNeverACandidate) {
  // B right after F (which overlaps it): nothing to consider.
  const std::vector<const TestSubmap*> maps = {&SubmapF(), &SubmapB()};
  Graph g(4);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  Closer c(DefaultOptions(), kMaxPoints, 4);
  Attempts at;
  const Result<std::size_t> added = CloseLast(c.closer, maps, g, at);
  ASSERT_TRUE(added.ok());
  EXPECT_EQ(*added, 0u);
  EXPECT_EQ(at.count, 0u);
  EXPECT_EQ(c.closer.Stats().candidates_considered, 0u);
  // Submap 0 has no past submaps at all.
  Attempts none;
  const std::vector<SubmapCloud> clouds = {CloudOf(SubmapF())};
  ASSERT_TRUE(
      c.closer.Close(0, clouds, g.graph, g.solver, [&none](const LoopAttempt& x) { none.Add(x); })
          .ok());
  EXPECT_EQ(none.count, 0u);
}

TEST(LoopClosure, NoOverlapIsRejectedBeforeIcp) {
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapF(), &SubmapC()};
  Graph g(4);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  Closer c(DefaultOptions(), kMaxPoints, 4);
  Attempts at;
  // Closing submap 2 before submap 0 was added is a pipeline error, not "no candidates".
  const std::vector<SubmapCloud> clouds = {CloudOf(SubmapA()), CloudOf(SubmapF()),
                                           CloudOf(SubmapC())};
  EXPECT_EQ(c.closer.Close(2, clouds, g.graph, g.solver, [&at](const LoopAttempt& x) { at.Add(x); })
                .status()
                .code(),
            ErrorCode::kFailedPrecondition);
  const Result<std::size_t> added = CloseLast(c.closer, maps, g, at);
  ASSERT_TRUE(added.ok());
  EXPECT_EQ(*added, 0u);
  EXPECT_EQ(at.count, 0u);
  EXPECT_EQ(c.closer.Stats().candidates_considered, 1u);
  EXPECT_EQ(Reason(c.closer.Stats(), LoopRejection::kOverlap), 1u);
  EXPECT_EQ(c.closer.Stats().attempted, 0u);
}

// The predicted overlap against a direct computation: the query's 0.5 m cells, the mean of
// each cell's points moved by T_c⁻¹ T_q (graph values), looked up among the candidate's cells.
double BruteForceOverlap(const TestSubmap& candidate, const TestSubmap& query, const Pose3& x_c,
                         const Pose3& x_q, double cell) {
  auto key = [cell](const Vec3& p) {
    return std::array<long, 3>{static_cast<long>(std::floor(p.x() / cell)),
                               static_cast<long>(std::floor(p.y() / cell)),
                               static_cast<long>(std::floor(p.z() / cell))};
  };
  std::set<std::array<long, 3>> occupied;
  for (const Eigen::Vector3f& p : candidate.points) occupied.insert(key(p.cast<double>()));
  std::map<std::array<long, 3>, std::pair<Vec3, int>> cells;
  for (const Eigen::Vector3f& p : query.points) {
    auto [it, fresh] = cells.try_emplace(key(p.cast<double>()), Vec3::Zero(), 0);
    auto& c = it->second;
    c.first += p.cast<double>();
    ++c.second;
  }
  const Pose3 T = x_c.Inverse() * x_q;
  int hits = 0;
  for (const auto& [k, c] : cells) {
    hits += occupied.count(key(T.Transform(c.first / c.second))) > 0 ? 1 : 0;
  }
  return static_cast<double>(hits) / static_cast<double>(cells.size());
}

TEST(LoopClosure, OverlapMatchesBruteForce) {
  // B's candidates A (large overlap) and D (partial); F is the previous submap.
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapD(), &SubmapF(), &SubmapB()};
  Graph g(8);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  LoopClosureOptions o = DefaultOptions();
  o.min_predicted_overlap = 0.05;
  Closer c(o, kMaxPoints, 8);
  Attempts at;
  ASSERT_TRUE(CloseLast(c.closer, maps, g, at).ok());
  ASSERT_EQ(at.count, 2u);
  // Best overlap first.
  EXPECT_GE(at.list[0].predicted_overlap, at.list[1].predicted_overlap);
  for (std::size_t i = 0; i < at.count; ++i) {
    const std::uint32_t cand = at.list[i].candidate;
    const double brute = BruteForceOverlap(*maps[cand], SubmapB(), g.graph.value(cand),
                                           g.graph.value(3), o.overlap_cell_m);
    EXPECT_NEAR(at.list[i].predicted_overlap, brute, 1e-12) << "candidate " << cand;
    EXPECT_GT(brute, 0.05);
    EXPECT_LT(brute, 1.0);
  }
  EXPECT_GT(at.list[0].predicted_overlap, at.list[1].predicted_overlap + 0.1);
  EXPECT_EQ(at.list[0].candidate, 0u);  // A overlaps B more than D does
}

// Σ_pred by numerical differentiation of L over both retractions, and the gate's statistic by
// direct construction: the query's points moved by each XYH error of the relative pose.
TEST(LoopClosure, GateStatisticMatchesBruteForce) {
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapF(), &SubmapB()};
  Graph g(8);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  Closer c(DefaultOptions(), kMaxPoints, 8);
  Attempts at;
  ASSERT_TRUE(CloseLast(c.closer, maps, g, at).ok());
  ASSERT_EQ(at.count, 1u);
  const Pose3 x_c = g.graph.value(0), x_q = g.graph.value(2);
  const Result<Eigen::Matrix<double, 12, 12>> joint = g.solver.JointMarginal(0, 2);
  ASSERT_TRUE(joint.ok());
  Eigen::Matrix<double, 3, 12> J;
  const double h = 1e-6;
  for (int k = 0; k < 12; ++k) {
    Vec6 d = Vec6::Zero();
    d[k % 6] = h;
    const bool on_c = k < 6;
    const Vec3 plus =
        geometry::RelativeXYH(on_c ? x_c.Retract(d) : x_c, on_c ? x_q : x_q.Retract(d));
    const Vec3 minus =
        geometry::RelativeXYH(on_c ? x_c.Retract(-d) : x_c, on_c ? x_q : x_q.Retract(-d));
    J.col(k) = (plus - minus) / (2 * h);
  }
  const Mat3 sigma = J * (*joint) * J.transpose();
  // The query's base pose for a relative XYH l (z, pitch and roll kept).
  const Vec3 l = geometry::RelativeXYH(x_c, x_q);
  const double yaw_c = geometry::ToEulerZYX(x_c.R).yaw_rad;
  const geometry::EulerZYX e_q = geometry::ToEulerZYX(x_q.R);
  auto query_pose = [&](const Vec3& xyh) {
    const Vec3 t(x_c.t.x() + std::cos(yaw_c) * xyh.x() - std::sin(yaw_c) * xyh.y(),
                 x_c.t.y() + std::sin(yaw_c) * xyh.x() + std::cos(yaw_c) * xyh.y(), x_q.t.z());
    return Pose3{FromEulerZYX(e_q.roll_rad, e_q.pitch_rad, yaw_c + xyh.z()), t};
  };
  ASSERT_NEAR((query_pose(l).t - x_q.t).norm(), 0.0, 1e-12);
  Mat3 M = Mat3::Zero();
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector3f& pf : SubmapB().points) {
    const Vec3 p = pf.cast<double>();
    Eigen::Matrix<double, 2, 3> A;
    for (int k = 0; k < 3; ++k) {
      Vec3 d = Vec3::Zero();
      d[k] = h;
      A.col(k) =
          (query_pose(l + d).Transform(p) - query_pose(l - d).Transform(p)).head<2>() / (2 * h);
    }
    M += A.transpose() * A;
    mean += (x_q.R * p).head<2>();
  }
  const double n = static_cast<double>(SubmapB().points.size());
  M /= n;
  mean /= n;
  double rho2 = 0;
  for (const Eigen::Vector3f& pf : SubmapB().points) {
    rho2 += ((x_q.R * pf.cast<double>()).head<2>() - mean).squaredNorm();
  }
  rho2 /= n;
  const Eigen::EigenSolver<Mat3> eig(sigma * M);
  const double lambda_max = eig.eigenvalues().real().maxCoeff();
  const double expected = rho2 / lambda_max;
  EXPECT_NEAR(at.list[0].mahalanobis, expected, 1e-5 * expected);
  EXPECT_GT(at.list[0].mahalanobis, DefaultOptions().mahalanobis_gate);
}

TEST(LoopClosure, UncertainPredictionFailsTheGate) {
  // Odometry with σ = 1 m per edge: the prediction says nothing about where B is.
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapF(), &SubmapB()};
  Graph g(4);
  BuildChain(g, Bases(maps), std::vector<Vec3>(3, Vec3::Zero()), Vec3(1.0, 1.0, 0.05));
  Closer c(DefaultOptions(), kMaxPoints, 4);
  Attempts at;
  ASSERT_TRUE(CloseLast(c.closer, maps, g, at).ok());
  EXPECT_EQ(at.count, 0u);
  EXPECT_EQ(Reason(c.closer.Stats(), LoopRejection::kMahalanobis), 1u);
  EXPECT_EQ(c.closer.Stats().attempted, 0u);
}

TEST(LoopClosure, SinglePlaneIsDegenerate) {
  const TestSubmap p0 = FloorSubmap(Pose6(0, 0, 1.5, 0, 0, 0), 0.0, 1);
  const TestSubmap p1 = FloorSubmap(Pose6(0.3, 0.2, 1.5, 0, 0, 10), 0.025, 2);
  const TestSubmap p2 = FloorSubmap(Pose6(0.2, 0.1, 1.5, 0, 0, 5), 0.0125, 3);
  const std::vector<const TestSubmap*> maps = {&p0, &p2, &p1};
  Graph g(4);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  // Target normals over 0.3 m (≈ 110 points here). Over 0.1 m (≈ 12 points) the normals' noise
  // alone constrains the plane's free directions to λ_min / λ_max ≈ 1.4e-3, above the 1e-3
  // gate (docs/loop-closures.md, "Normals and degeneracy").
  LoopClosureOptions o = DefaultOptions();
  o.normal_radius_m = 0.3f;
  Closer c(o, kMaxPoints, 4);
  Attempts at;
  const Result<std::size_t> added = CloseLast(c.closer, maps, g, at);
  ASSERT_TRUE(added.ok());
  EXPECT_EQ(*added, 0u);
  ASSERT_EQ(at.count, 1u);
  EXPECT_FALSE(at.list[0].accepted);
  EXPECT_EQ(at.list[0].reason, LoopRejection::kDegenerate);
  EXPECT_LT(at.list[0].degeneracy, 1e-3);
  EXPECT_EQ(Reason(c.closer.Stats(), LoopRejection::kDegenerate), 1u);
}

// Closes the last of `maps` with options `o`; the one attempt that makes (a default one when
// there is not exactly one, after a failure).
LoopAttempt OnlyAttempt(const std::vector<const TestSubmap*>& maps, Graph& g,
                        const LoopClosureOptions& o) {
  Closer c(o, kMaxPoints, 4);
  Attempts at;
  EXPECT_TRUE(CloseLast(c.closer, maps, g, at).ok());
  EXPECT_EQ(at.count, 1u);
  return at.count == 1 ? at.list[0] : LoopAttempt{};
}

// A wall alone: with partial closures (loop_closure.partial_closures) a closure that measures x and
// heading, with y held at the prediction and Γ saying nothing along it; without them, degenerate.
TEST(LoopClosure, AWallAloneIsAPartialClosure) {
  const TestSubmap p0 = WallSubmap(Pose6(0, 0, 1.5, 0, 0, 0), 0.0, 1);
  const TestSubmap p1 = WallSubmap(Pose6(0.3, 0.2, 1.5, 0, 0, 10), 0.025, 2);
  const TestSubmap p2 = WallSubmap(Pose6(0.2, 0.1, 1.5, 0, 0, 5), 0.0125, 3);
  const std::vector<const TestSubmap*> maps = {&p0, &p2, &p1};
  const Vec3 truth = geometry::RelativeXYH(p0.base, p1.base);
  for (const bool partial : {true, false}) {
    Graph g(4);
    BuildChain(g, Bases(maps), ChainBias(maps.size()));
    const Vec3 predicted = geometry::RelativeXYH(g.graph.value(0), g.graph.value(2));
    LoopClosureOptions o = DefaultOptions();
    EXPECT_TRUE(o.icp.hold_weak)
        << "partial closures are on by default (docs/loop-closures.md §14)";
    o.icp.hold_weak = partial;
    const LoopAttempt a = OnlyAttempt(maps, g, o);
    if (!partial) {
      EXPECT_EQ(a.reason, LoopRejection::kDegenerate);
      EXPECT_FALSE(a.partial);
      continue;
    }
    ASSERT_TRUE(a.accepted) << LoopRejectionName(a.reason);
    EXPECT_TRUE(a.partial);
    // x and heading measured; y where the prediction put it (the wall runs along y).
    EXPECT_NEAR(a.measured_xyh.x(), truth.x(), 0.01);
    EXPECT_NEAR(a.measured_xyh.z(), truth.z(), 0.1 * kDeg);
    // Held along the wall at the wall's centroid, 2 m from the base: the heading's correction
    // (0.6°) about that centroid moves the base by about 2 cm in y, no more.
    EXPECT_NEAR(a.measured_xyh.y(), predicted.y(), 0.03);
    EXPECT_GT(std::abs(a.measured_xyh.y() - truth.y()), 0.05);  // so that holding it shows
    // Γ: one direction without information, along y; the others as tight as ICP makes them.
    const Eigen::SelfAdjointEigenSolver<Mat3> eig(a.covariance);
    EXPECT_GE(eig.eigenvalues()[2], 1.0);
    EXPECT_LT(eig.eigenvalues()[1], 1e-3);
    EXPECT_GT(std::abs(eig.eigenvectors().col(2).y()), 0.99);
  }
}

// The held motion of a partial closure is a turn about the arc's axis: Γ's direction without
// information must be that motion as the graph sees it (carried from ICP's centroid to the
// candidate's origin), so that the measurement's error lies along it and nowhere else.
TEST(LoopClosure, APartialClosureHoldsTheTurnAboutACurvedWallsAxis) {
  const TestSubmap p0 = ArcSubmap(Pose6(0.4, 0.1, 1.5, 0, 0, 0), 1);
  const TestSubmap p2 = ArcSubmap(Pose6(0.6, 0.3, 1.5, 0, 0, 5), 2);
  const TestSubmap p1 = ArcSubmap(Pose6(0.7, 0.5, 1.5, 0, 0, 10), 3);
  const std::vector<const TestSubmap*> maps = {&p0, &p2, &p1};
  std::vector<Vec3> bias(3, Vec3::Zero());
  bias[2] = Vec3(0.02, -0.03, 2.0 * kDeg);
  Graph g(4);
  BuildChain(g, Bases(maps), bias);
  LoopClosureOptions o = DefaultOptions();
  o.icp.hold_weak = true;
  const LoopAttempt a = OnlyAttempt(maps, g, o);
  ASSERT_TRUE(a.accepted) << LoopRejectionName(a.reason);
  ASSERT_TRUE(a.partial);
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(a.covariance);
  ASSERT_GE(eig.eigenvalues()[2], 1.0);
  const Vec3 free = eig.eigenvectors().col(2);
  // That direction is the turn about the axis: heading and the matching slide, not heading
  // alone (the axis is 1.2 m from the query's base).
  EXPECT_GT(free.head<2>().norm(), 0.3 * std::abs(free.z())) << free.transpose();
  Vec3 e = a.measured_xyh - geometry::RelativeXYH(p0.base, p1.base);
  e.z() = geometry::WrapAngle(e.z());
  const Vec3 across = e - free * free.dot(e);
  EXPECT_GT(std::abs(free.dot(e)), 0.01) << "the prediction's error along the held turn";
  EXPECT_LT(across.head<2>().norm(), 5e-3) << e.transpose() << " / " << free.transpose();
  EXPECT_LT(std::abs(across.z()), 0.05 * kDeg);
}

TEST(LoopClosure, ConfidentlyWrongSeedIsRejected) {
  // The last odometry edge is 0.7 m off but claims σ = 1 cm: ICP is seeded far from the truth
  // and whatever it finds disagrees with the prediction or fits badly.
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapF(), &SubmapB()};
  std::vector<Vec3> bias(3, Vec3::Zero());
  bias[2] = Vec3(0.5, 0.5, 0);
  Graph g(4);
  BuildChain(g, Bases(maps), bias, Vec3(1e-4, 1e-4, 1e-6));
  LoopClosureOptions o = DefaultOptions();
  o.min_predicted_overlap = 0.05;  // so that the far seed still reaches ICP
  Closer c(o, kMaxPoints, 4);
  Attempts at;
  const std::size_t factors = g.graph.num_factors();
  const Result<std::size_t> added = CloseLast(c.closer, maps, g, at);
  ASSERT_TRUE(added.ok());
  EXPECT_EQ(*added, 0u);
  ASSERT_EQ(at.count, 1u);
  const LoopAttempt& a = at.list[0];
  EXPECT_FALSE(a.accepted);
  EXPECT_TRUE(a.reason == LoopRejection::kFewInliers || a.reason == LoopRejection::kInconsistent ||
              a.reason == LoopRejection::kRmse || a.reason == LoopRejection::kNotConverged)
      << LoopRejectionName(a.reason);
  EXPECT_EQ(g.graph.num_factors(), factors);
}

TEST(LoopClosure, CapacityIsCountedNotExceeded) {
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapF(), &SubmapB()};
  Graph g(4);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  LoopClosureOptions o = DefaultOptions();
  o.max_loop_closures = 0;
  Closer c(o, kMaxPoints, 4);
  Attempts at;
  const std::size_t factors = g.graph.num_factors();
  const Result<std::size_t> added = CloseLast(c.closer, maps, g, at);
  ASSERT_TRUE(added.ok());
  EXPECT_EQ(*added, 0u);
  ASSERT_EQ(at.count, 1u);
  EXPECT_EQ(at.list[0].reason, LoopRejection::kCapacity);
  EXPECT_EQ(Reason(c.closer.Stats(), LoopRejection::kCapacity), 1u);
  EXPECT_EQ(g.graph.num_factors(), factors);
}

// The closer's two-stage ICP set up independently (docs/loop-closures.md): from the graph's
// prediction with the configured reach, then from its result with 3 RMSE in [r/10, r].
registration::IcpResult IndependentIcp(const TestSubmap& candidate, const TestSubmap& query,
                                       const Pose3& x_c, const Pose3& x_q,
                                       const LoopClosureOptions& o) {
  features::OwnedCloudBundle target(candidate.points.size(), 0);
  EXPECT_TRUE(target->SetPoints(candidate.points).ok());
  EXPECT_TRUE(target->ComputeNormals(o.normal_radius_m, candidate.viewpoint).ok());
  const Pose3 seed = x_c.Inverse() * x_q;
  registration::Mat4 S = registration::Mat4::Identity();
  S.topLeftCorner<3, 3>() = seed.R;
  S.topRightCorner<3, 1>() = seed.t;
  registration::IcpOptions coarse = o.icp;
  coarse.up = x_c.R.transpose() * Vec3::UnitZ();  // x, y and heading solved, as in a closure
  const Result<registration::IcpResult> r1 =
      registration::Align(query.points, target->tree(), target->normals(), S, coarse);
  EXPECT_TRUE(r1.ok() && r1->converged);
  registration::IcpOptions fine = coarse;
  const double reach = static_cast<double>(o.icp.max_correspondence_m);
  fine.max_correspondence_m = static_cast<float>(std::clamp(3 * r1->rmse, reach / 10, reach));
  const Result<registration::IcpResult> r2 =
      registration::Align(query.points, target->tree(), target->normals(), r1->transform, fine);
  EXPECT_TRUE(r2.ok() && r2->converged);
  return *r2;
}

// ICP's covariance (the inverse of its information over the motions it solves, x, y and the
// rotation about the vertical, a perturbation T ← S(δ) T about the candidate's origin) carried to
// L(x_c, x_c T) by numerical differentiation.
Mat3 IcpCovarianceXyh(const registration::IcpResult& r, const Pose3& x_c) {
  const Pose3 T{geometry::ProjectToSO3(r.transform.topLeftCorner<3, 3>()),
                r.transform.topRightCorner<3, 1>()};
  Eigen::Matrix<double, 3, 6> F;
  const double h = 1e-6;
  auto moved = [&](const Vec6& delta) {
    const Pose3 step{geometry::ExpSO3(delta.tail<3>()), delta.head<3>()};
    return geometry::RelativeXYH(x_c, x_c * (step * T));
  };
  for (int k = 0; k < 6; ++k) {
    Vec6 d = Vec6::Zero();
    d[k] = h;
    F.col(k) = (moved(d) - moved(-d)) / (2 * h);
  }
  const Eigen::Matrix<double, 6, 3> P = registration::XyhBasis(x_c.R.transpose() * Vec3::UnitZ());
  const Mat3 information = P.transpose() * r.information * P;
  return F * P * information.inverse() * P.transpose() * F.transpose();
}

// a ⪰ b up to `tolerance` × ‖b‖.
::testing::AssertionResult LoewnerAtLeast(const Mat3& a, const Mat3& b, double tolerance = 1e-12) {
  const Mat3 d = a - b;
  const double low =
      Eigen::SelfAdjointEigenSolver<Mat3>(0.5 * (d + d.transpose())).eigenvalues().minCoeff();
  if (low >= -tolerance * b.norm()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "a - b has eigenvalue " << low << " (|b| " << b.norm() << ")";
}

// Γ against its definition, with the floor made negligible so that ICP's part shows.
TEST(LoopClosure, GammaIsIcpCovariancePropagatedToXyh) {
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapF(), &SubmapB()};
  Graph g(8);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  LoopClosureOptions o = DefaultOptions();
  o.covariance_floor_xyh = Vec3(1e-14, 1e-14, 1e-16);
  Closer c(o, kMaxPoints, 8);
  const Pose3 x_c = g.graph.value(0), x_q = g.graph.value(2);
  Attempts at;
  ASSERT_TRUE(CloseLast(c.closer, maps, g, at).ok());
  ASSERT_EQ(at.count, 1u);
  const registration::IcpResult r = IndependentIcp(SubmapA(), SubmapB(), x_c, x_q, o);
  const Pose3 T{geometry::ProjectToSO3(r.transform.topLeftCorner<3, 3>()),
                r.transform.topRightCorner<3, 1>()};
  EXPECT_NEAR((at.list[0].measured_xyh - geometry::RelativeXYH(x_c, x_c * T)).norm(), 0.0, 1e-12);
  const Mat3 gamma = IcpCovarianceXyh(r, x_c);
  const Mat3& got = at.list[0].covariance;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(got(i, j), gamma(i, j), 1e-4 * std::sqrt(gamma(i, i) * gamma(j, j)))
          << i << "," << j;
    }
  }
}

// The floor: Γ ⪰ diag(floor) and Γ ⪰ ICP's covariance, raised only where ICP is tighter.
TEST(LoopClosure, FloorRaisesOnlyDirectionsTighterThanIt) {
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapF(), &SubmapB()};
  const LoopClosureOptions defaults = DefaultOptions();
  Mat3 icp;
  {
    Graph g(8);
    BuildChain(g, Bases(maps), ChainBias(maps.size()));
    icp = IcpCovarianceXyh(
        IndependentIcp(SubmapA(), SubmapB(), g.graph.value(0), g.graph.value(2), defaults),
        g.graph.value(0));
  }
  // On the tank ICP is far tighter than the default floor: Γ is the floor.
  EXPECT_LT(icp(0, 0), 0.1 * defaults.covariance_floor_xyh[0]);
  EXPECT_LT(icp(2, 2), 0.1 * defaults.covariance_floor_xyh[2]);
  for (const Vec3& floor :
       {defaults.covariance_floor_xyh, Vec3(10 * icp(0, 0), 0.1 * icp(1, 1), 1.0 * icp(2, 2))}) {
    Graph g(8);
    BuildChain(g, Bases(maps), ChainBias(maps.size()));
    LoopClosureOptions o = defaults;
    o.covariance_floor_xyh = floor;
    Closer c(o, kMaxPoints, 8);
    Attempts at;
    ASSERT_TRUE(CloseLast(c.closer, maps, g, at).ok());
    ASSERT_EQ(at.count, 1u);
    const Mat3& G = at.list[0].covariance;
    EXPECT_TRUE(LoewnerAtLeast(G, Mat3(floor.asDiagonal())));
    EXPECT_TRUE(LoewnerAtLeast(G, icp, 1e-3));  // icp is numerically differentiated
    for (int i = 0; i < 3; ++i) {
      EXPECT_GE(G(i, i), floor[i] * (1 - 1e-9));
      EXPECT_LE(G(i, i), (floor[i] + icp(i, i)) * (1 + 1e-9));  // no more than both together
    }
    EXPECT_LT((G - G.transpose()).norm(), 1e-15 * G.norm());
  }
  // The default case exactly: every whitened direction raised, Γ = diag(floor).
  Graph g(8);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  Closer c(defaults, kMaxPoints, 8);
  Attempts at;
  ASSERT_TRUE(CloseLast(c.closer, maps, g, at).ok());
  ASSERT_EQ(at.count, 1u);
  EXPECT_LT((at.list[0].covariance - Mat3(defaults.covariance_floor_xyh.asDiagonal())).norm(),
            1e-9 * defaults.covariance_floor_xyh[0]);
}

TEST(LoopClosure, ConvergedButInconsistentIsRejected) {
  // The last odometry edge is 25 cm off but claims σ = 1 cm: ICP, within its reach, finds the
  // truth, which the prediction cannot explain.
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapF(), &SubmapB()};
  std::vector<Vec3> bias(3, Vec3::Zero());
  bias[2] = Vec3(0.2, -0.15, 0);
  Graph g(4);
  BuildChain(g, Bases(maps), bias, Vec3(1e-4, 1e-4, 1e-6));
  Closer c(DefaultOptions(), kMaxPoints, 4);
  Attempts at;
  ASSERT_TRUE(CloseLast(c.closer, maps, g, at).ok());
  ASSERT_EQ(at.count, 1u);
  const LoopAttempt& a = at.list[0];
  EXPECT_EQ(a.reason, LoopRejection::kInconsistent);
  EXPECT_TRUE(a.converged);
  const Vec3 truth = geometry::RelativeXYH(SubmapA().base, SubmapB().base);
  EXPECT_LT((a.measured_xyh - truth).head<2>().norm(), 0.03);
  EXPECT_GT(a.consistency_chi2, 100.0);
  EXPECT_EQ(Reason(c.closer.Stats(), LoopRejection::kInconsistent), 1u);
}

TEST(LoopClosure, AddSubmapAndCloseDoNotAllocate) {
  const std::vector<const TestSubmap*> maps = {&SubmapA(), &SubmapF(), &SubmapB()};
  Graph g(4);
  BuildChain(g, Bases(maps), ChainBias(maps.size()));
  Closer c(DefaultOptions(), kMaxPoints, 4);
  const std::vector<SubmapCloud> clouds = {CloudOf(SubmapA()), CloudOf(SubmapF()),
                                           CloudOf(SubmapB())};
  Attempts at;
  Result<std::size_t> added = std::size_t{0};
  {
    glossy::testing::ScopedNoAllocation guard("loop closure");
    for (std::uint32_t i = 0; i < 3; ++i) ASSERT_TRUE(c.closer.AddSubmap(i, clouds[i]).ok());
    added =
        c.closer.Close(2, clouds, g.graph, g.solver, [&at](const LoopAttempt& a) { at.Add(a); });
  }
  ASSERT_TRUE(added.ok());
  EXPECT_EQ(*added, 1u);
}
}  // namespace
}  // namespace glossy::mission
