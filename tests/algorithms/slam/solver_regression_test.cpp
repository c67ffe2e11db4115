// SPDX-License-Identifier: MIT
// Regression tests from the review of the incremental solver: loop closures between old
// poses, several poses per update, fixed poses, failed updates and chordal initialisation.
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "geometry/projections.hpp"
#include "slam/g2o_io.hpp"
#include "slam/uncertainty.hpp"
#include "slam_fixture.hpp"
#include "temp_path.hpp"

namespace glossy::slam {
namespace {

using geometry::FromEulerZYX;
using testing::DenseInformation;
using testing::Problem;

struct Walk {
  std::vector<Pose3> init;
  std::vector<Factor> factors;
  std::vector<std::size_t> step_of_factor;
};

// n poses; odometry XYH + ZPR; loops; prior on 0.
Walk MakeWalk(std::size_t n, std::mt19937& rng) {
  Walk w;
  std::normal_distribution<double> noise(0, 0.05);
  Pose3 truth = Pose3::Identity();
  std::vector<Pose3> truths;
  const Vec3 psi(4.14e-3, 4.14e-3, 2.7e-5), phi(1e-5, 1e-8, 1e-8);
  for (std::uint32_t i = 0; i < n; ++i) {
    const double s = 0.3 * static_cast<double>(i);
    if (i > 0)
      truth = Pose3{FromEulerZYX(0.01 * noise(rng), 0.01 * noise(rng),
                                 geometry::ToEulerZYX(truth.R).yaw_rad + 0.3),
                    truth.t + Vec3(std::cos(s), std::sin(s), 0.1 * noise(rng))};
    truths.push_back(truth);
    Pose3 init = truth;
    init.t += Vec3(noise(rng), noise(rng), noise(rng));
    w.init.push_back(init);
    if (i == 0) {
      Vec6 var;
      var << 1e-6, 1e-6, 1e-6, 1e-8, 1e-8, 1e-8;
      w.factors.push_back(*MakePrior(0, truth, var));
    } else {
      Vec3 u = geometry::RelativeXYH(truths[i - 1], truth);
      u += Vec3(noise(rng) * 0.06, noise(rng) * 0.06, noise(rng) * 0.005);
      w.factors.push_back(*MakeOdometryXYH(i - 1, i, u, psi));
    }
    w.factors.push_back(*MakeAbsoluteZPR(i, geometry::AbsoluteZPR(truth), phi));
  }
  return w;
}

void AddLoop(Walk& w, std::uint32_t j, std::uint32_t i, std::mt19937& rng) {
  std::normal_distribution<double> noise(0, 0.02);
  // measured from the init (noisy) to create tension
  Vec3 l =
      geometry::RelativeXYH(w.init[j], w.init[i]) + Vec3(noise(rng), noise(rng), 0.01 * noise(rng));
  w.factors.push_back(*MakeLoopXYH(j, i, l, Mat3(Vec3(1e-3, 1e-3, 1e-4).asDiagonal())));
}

// Incremental: vars added in chunks; loop closures between OLD vars added in separate updates.
TEST(SolverRegression, IncrementalMatchesBatchWithOldOldLoopsChunksAndAFixedPose) {
  for (int variant = 0; variant < 4; ++variant) {
    std::mt19937 rng(100 + variant);
    const std::size_t n = 40;
    Walk w = MakeWalk(n, rng);
    const std::size_t base_factors = w.factors.size();
    // loops between old vars (added late)
    std::vector<std::pair<std::uint32_t, std::uint32_t>> loops = {{3, 12},  {5, 20},  {1, 25},
                                                                  {10, 30}, {15, 35}, {2, 38}};
    for (auto [a, b] : loops) AddLoop(w, a, b, rng);
    const std::uint32_t fixed_var = variant >= 2 ? 17 : UINT32_MAX;
    const std::size_t chunk = variant % 2 == 0 ? 3 : 1;

    Problem batch(n + 4, 400), inc(n + 4, 400);
    for (std::size_t v = 0; v < n; ++v)
      ASSERT_TRUE(batch.graph.AddVariable(w.init[v], v == fixed_var).ok());
    for (auto& f : w.factors) ASSERT_TRUE(batch.graph.AddFactor(f).ok());
    SolverOptions so;
    so.method = SolverOptions::Method::kGaussNewton;
    so.max_iterations = 50;
    auto bs = batch.solver.Optimize(batch.graph, so);
    ASSERT_TRUE(bs.ok()) << bs.status().message();

    IncrementalOptions o;
    o.batch_interval = 0;
    o.relinearize_threshold = 1e-9;
    o.max_iterations = 50;
    std::size_t nf = 0;
    std::size_t next_loop = 0;
    std::size_t v = 0;
    int updates = 0;
    while (v < n) {
      const std::size_t end = std::min(n, v + chunk);
      for (; v < end; ++v) {
        const auto id = static_cast<std::uint32_t>(v);
        ASSERT_TRUE(
            inc.graph
                .AddVariable((v == 0 || id == fixed_var) ? w.init[v] : inc.graph.value(id - 1),
                             id == fixed_var)
                .ok());
      }
      while (nf < base_factors) {
        const Factor& f = w.factors[nf];
        if (std::max(f.a, f.b) >= v) break;
        ASSERT_TRUE(inc.graph.AddFactor(f).ok());
        ++nf;
      }
      auto u = inc.solver.Update(inc.graph, o);
      ASSERT_TRUE(u.ok()) << u.status().message();
      ++updates;
      // Old-old loop closure in its own update (no new variables)
      while (next_loop < loops.size() && loops[next_loop].second + 3 < v) {
        ASSERT_TRUE(inc.graph.AddFactor(w.factors[base_factors + next_loop]).ok());
        ++next_loop;
        auto u2 = inc.solver.Update(inc.graph, o);
        ASSERT_TRUE(u2.ok()) << u2.status().message();
        EXPECT_FALSE(u2->reordered);
      }
    }
    while (next_loop < loops.size()) {
      ASSERT_TRUE(inc.graph.AddFactor(w.factors[base_factors + next_loop]).ok());
      ++next_loop;
      ASSERT_TRUE(inc.solver.Update(inc.graph, o).ok());
    }
    // a few more no-op updates to converge
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(inc.solver.Update(inc.graph, o).ok());
    ASSERT_EQ(inc.graph.num_factors(), batch.graph.num_factors());
    const double cb = batch.graph.Chi2(), ci = inc.graph.Chi2();
    double maxdiff = 0;
    for (std::uint32_t q = 0; q < n; ++q)
      maxdiff = std::max(maxdiff, (inc.graph.value(q).t - batch.graph.value(q).t).norm());
    EXPECT_LT(maxdiff, 1e-6) << "variant " << variant;
    EXPECT_NEAR(ci, cb, 1e-6 * cb) << "variant " << variant;
    // Marginals: compare incremental factor vs dense inverse at inc graph values
    const Eigen::MatrixXd cov = DenseInformation(inc.graph).inverse();
    for (std::uint32_t q : {0u, 12u, 20u, 39u}) {
      if (q == fixed_var) continue;
      auto m = inc.solver.Marginal(q);
      ASSERT_TRUE(m.ok());
      int col = 0;
      for (std::uint32_t k = 0; k < q; ++k)
        if (k != fixed_var) ++col;
      Mat6 e = cov.block<6, 6>(6 * col, 6 * col);
      EXPECT_LT((*m - e).norm(), 1e-5 * e.norm()) << "variant " << variant << " var " << q;
    }
  }
}

// Capacity failure inside Update, then Marginal.
TEST(SolverRegression, NoMarginalIsServedAfterAFailedUpdate) {
  std::mt19937 rng(9);
  Walk w = MakeWalk(12, rng);
  Problem p(20, 100, /*blocks=*/14);
  IncrementalOptions o;
  o.batch_interval = 0;
  std::size_t nf = 0;
  for (std::uint32_t v = 0; v < 12; ++v) {
    ASSERT_TRUE(p.graph.AddVariable(w.init[v]).ok());
    while (nf < w.factors.size() && std::max(w.factors[nf].a, w.factors[nf].b) <= v)
      ASSERT_TRUE(p.graph.AddFactor(w.factors[nf++]).ok());
    if (v == 10) {  // add loops 0-10 to generate fill
      ASSERT_TRUE(p.graph.AddFactor(*MakeLoopXYH(0, 10, Vec3(0, 0, 0), Mat3::Identity())).ok());
      ASSERT_TRUE(p.graph.AddFactor(*MakeLoopXYH(1, 9, Vec3(0, 0, 0), Mat3::Identity())).ok());
    }
    auto u = p.solver.Update(p.graph, o);
    if (!u.ok()) {
      EXPECT_EQ(u.status().code(), ErrorCode::kCapacityExceeded) << u.status().message();
      auto m = p.solver.Marginal(v);
      auto m0 = p.solver.Marginal(2);
      EXPECT_FALSE(m.ok() || m0.ok()) << "marginal served from an invalid factor";
      return;
    }
  }
  FAIL() << "no capacity failure";
}

// A failed partial factorisation followed by a keep-analysis forgets that a column was never
// refactored.
TEST(SolverRegression, AFailedFactorisationIsRecomputedAfterReanalysis) {
  Problem p(10, 20);
  Mat6 info = Mat6::Identity();
  auto between = [&](std::uint32_t a, std::uint32_t b, Vec3 t) {
    ASSERT_TRUE(p.graph.AddFactor(*MakeBetween(a, b, Pose3{Mat3::Identity(), t}, info)).ok());
  };
  ASSERT_TRUE(p.graph.AddVariable(Pose3::Identity(), true).ok());                   // 0 fixed
  ASSERT_TRUE(p.graph.AddVariable(Pose3{Mat3::Identity(), Vec3(1.1, 0, 0)}).ok());  // 1
  between(0, 1, Vec3(1, 0, 0));
  IncrementalOptions o;
  o.batch_interval = 0;
  ASSERT_TRUE(p.solver.Update(p.graph, o).ok());
  // var 2: only XYH from 1 (z, pitch, roll free) -> not PD; var 3: well constrained, other tree.
  ASSERT_TRUE(p.graph.AddVariable(Pose3{Mat3::Identity(), Vec3(2, 0, 0)}).ok());    // 2
  ASSERT_TRUE(p.graph.AddVariable(Pose3{Mat3::Identity(), Vec3(0, 1.2, 0)}).ok());  // 3
  ASSERT_TRUE(p.graph.AddFactor(*MakeOdometryXYH(1, 2, Vec3(1, 0, 0), Vec3::Ones())).ok());
  between(0, 3, Vec3(0, 1, 0));
  auto u1 = p.solver.Update(p.graph, o);
  EXPECT_FALSE(u1.ok()) << "pose 2's z, pitch and roll are unconstrained";
  // The caller fixes the problem and continues.
  ASSERT_TRUE(p.graph.AddFactor(*MakeAbsoluteZPR(2, Vec3::Zero(), Vec3::Ones())).ok());
  ASSERT_TRUE(p.graph.AddVariable(Pose3{Mat3::Identity(), Vec3(3, 0, 0)}).ok());  // 4
  between(2, 4, Vec3(1, 0, 0));
  auto u2 = p.solver.Update(p.graph, o);
  ASSERT_TRUE(u2.ok()) << u2.status().message();
  EXPECT_LT((p.graph.value(3).t - Vec3(0, 1, 0)).norm(), 1e-6);
  auto m = p.solver.Marginal(3);
  ASSERT_TRUE(m.ok());
  EXPECT_TRUE(m->allFinite());
}

TEST(SolverRegression, UpdateAfterChordalInitialisationStartsFromIt) {
  auto build = [](Problem& q) {
    std::mt19937 r2(8);
    std::normal_distribution<double> noise(0, 0.05);
    const int n = 20;
    for (int i = 0; i < n; ++i) {
      // poor initial guess: everything near the origin
      ASSERT_TRUE(
          q.graph
              .AddVariable(Pose3{FromEulerZYX(0, 0, noise(r2)), Vec3(noise(r2), noise(r2), 0)},
                           i == 0)
              .ok());
    }
    const Pose3 step{FromEulerZYX(0, 0, 2 * std::numbers::pi / n), Vec3(1, 0, 0)};
    for (int i = 1; i <= n; ++i)
      ASSERT_TRUE(q.graph.AddFactor(*MakeBetween(i - 1, i % n, step, Mat6::Identity())).ok());
  };
  Problem p(30, 60), ref(30, 60);
  build(p);
  build(ref);
  ASSERT_TRUE(p.solver.InitializeChordal(p.graph).ok());
  const double chordal_chi2 = p.graph.Chi2();
  IncrementalOptions o;
  o.batch_interval = 0;
  o.max_iterations = 1;
  auto u = p.solver.Update(p.graph, o);
  ASSERT_TRUE(u.ok()) << u.status().message();
  ASSERT_TRUE(ref.solver.InitializeChordal(ref.graph).ok());
  SolverOptions so;
  so.method = SolverOptions::Method::kGaussNewton;
  so.max_iterations = 1;
  ASSERT_TRUE(ref.solver.Optimize(ref.graph, so).ok());
  EXPECT_TRUE(u->reordered) << "the first update after chordal initialisation is a batch step";
  EXPECT_NEAR(p.graph.Chi2(), ref.graph.Chi2(), 1e-9);
  EXPECT_LT(p.graph.Chi2(), 2 * chordal_chi2 + 1e-9);
}
TEST(SolverRegression, ChordalInitialisationChecksTheFactorCapacity) {
  // graph holds 40 factors, solver capacity 5 factors
  std::vector<std::byte> mem(PoseGraph::RequiredBytes(30, 40) +
                             PoseGraphSolver::RequiredBytes({30, 5, 500}) + (1 << 20));
  alloc::Arena arena;
  arena.Init(mem);
  PoseGraph g;
  ASSERT_TRUE(g.Init(arena, 30, 40).ok());
  PoseGraphSolver s;
  ASSERT_TRUE(s.Init(arena, {30, 5, 500}).ok());
  for (int i = 0; i < 30; ++i)
    ASSERT_TRUE(g.AddVariable(Pose3{Mat3::Identity(), Vec3(i, 0, 0)}, i == 0).ok());
  for (int i = 1; i < 30; ++i)
    ASSERT_TRUE(g.AddFactor(*MakeBetween(i - 1, i, Pose3{Mat3::Identity(), Vec3(1, 0, 0)},
                                         Mat6::Identity()))
                    .ok());
  Status st = s.InitializeChordal(g);
  EXPECT_EQ(st.code(), ErrorCode::kCapacityExceeded) << st.message();
}
TEST(SolverRegression, G2oFixLinesAreChecked) {
  const std::string path = glossy::testing::TempPath("fix.g2o").string();
  const std::string v0 = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n";
  std::ofstream(path) << v0 << "FIX 0 abc\n";
  Result<G2oGraph> r = ReadG2o(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(":2: bad vertex id 'abc' in FIX"), std::string_view::npos);
  std::ofstream(path) << v0 << "FIX -3\n";
  EXPECT_FALSE(ReadG2o(path).ok());
  std::ofstream(path) << v0 << "\nFIX 5\n";
  r = ReadG2o(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(":3: FIX of missing vertex 5"), std::string_view::npos);
  std::ofstream(path) << "VERTEX_SE3:QUAT 99999999999999999999999 0 0 0 0 0 0 1\n";
  r = ReadG2o(path);
  ASSERT_FALSE(r.ok()) << "an id that does not fit 64 bits";
  EXPECT_NE(r.status().message().find(":1: bad vertex id"), std::string_view::npos);
}

TEST(SolverRegression, AHandBuiltSelfLoopIsRefused) {
  Problem p(2, 2);
  ASSERT_TRUE(p.graph.AddVariable(Pose3::Identity()).ok());
  Factor f = *MakeBetween(0, 1, Pose3::Identity(), Mat6::Identity());
  f.b = 0;
  EXPECT_EQ(p.graph.AddFactor(f).code(), ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace glossy::slam
