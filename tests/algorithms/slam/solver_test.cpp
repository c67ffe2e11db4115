// SPDX-License-Identifier: MIT
#include "slam/solver.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "geometry/projections.hpp"
#include "no_allocation.hpp"
#include "slam/block_cholesky.hpp"
#include "slam/uncertainty.hpp"
#include "slam_fixture.hpp"

namespace glossy::slam {
namespace {

using geometry::FromEulerZYX;
using testing::DenseInformation;
using testing::Problem;

TEST(BlockCholesky, SolvesLikeADenseCholeskyAndRefactorsPartially) {
  // A random block pattern: a chain plus random long edges, SPD by construction.
  std::mt19937 rng(21);
  constexpr std::size_t n = 30;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
  for (std::uint32_t i = 1; i < n; ++i) edges.emplace_back(i, i - 1);
  std::uniform_int_distribution<std::uint32_t> pick(0, n - 1);
  for (int k = 0; k < 25; ++k) {
    const std::uint32_t a = pick(rng), b = pick(rng);
    if (a != b) edges.emplace_back(std::max(a, b), std::min(a, b));
  }
  std::vector<std::byte> memory(BlockCholesky::RequiredBytes(n, n * n, edges.size()));
  alloc::Arena arena(memory);
  BlockCholesky chol;
  ASSERT_TRUE(chol.Init(arena, n, n * n, edges.size()).ok());
  ASSERT_TRUE(chol.Analyze(n, edges).ok());

  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6 * n, 6 * n);
  std::normal_distribution<double> g(0, 1);
  auto random_block = [&] {
    Mat6 B;
    for (int i = 0; i < 36; ++i) B.data()[i] = g(rng);
    return B;
  };
  auto fill = [&](double diag_boost) {
    H.setZero();
    for (std::size_t j = 0; j < n; ++j) chol.HDiag(j).setZero();
    for (std::size_t s = 0; s < chol.num_blocks(); ++s) chol.HOff(s).setZero();
    for (const auto& [r, c] : edges) {
      const Mat6 B = random_block();
      H.block<6, 6>(6 * r, 6 * c) += B;
      H.block<6, 6>(6 * c, 6 * r) += B.transpose();
      chol.HOff(static_cast<std::size_t>(chol.Find(r, c))) += B;
    }
    for (std::size_t j = 0; j < n; ++j) {
      const Mat6 A = random_block();
      const Mat6 D = A * A.transpose() + diag_boost * Mat6::Identity();
      H.block<6, 6>(6 * j, 6 * j) = D;
      chol.HDiag(j) = D;
    }
  };
  fill(60.0);
  ASSERT_TRUE(chol.Factorize(0, {}).ok());
  std::vector<Vec6> r(n);
  Eigen::VectorXd rhs(6 * n);
  for (std::size_t j = 0; j < n; ++j) {
    r[j] = Vec6::Random();
    rhs.segment<6>(6 * j) = r[j];
  }
  const Eigen::VectorXd expected = H.llt().solve(rhs);
  chol.Solve(r);
  for (std::size_t j = 0; j < n; ++j) EXPECT_LT((r[j] - expected.segment<6>(6 * j)).norm(), 1e-9);

  // Change one diagonal block: the partial refactorisation equals a full one.
  const std::size_t changed = 17;
  chol.HDiag(changed) += 5.0 * Mat6::Identity();
  H.block<6, 6>(6 * changed, 6 * changed) += 5.0 * Mat6::Identity();
  std::vector<std::uint8_t> dirty(n, 0);
  dirty[changed] = 1;
  const Result<std::size_t> partial = chol.Factorize(0, dirty);
  ASSERT_TRUE(partial.ok());
  EXPECT_LT(*partial, n) << "only the changed column and its ancestors";
  for (std::size_t j = 0; j < n; ++j) r[j] = rhs.segment<6>(6 * j);
  chol.Solve(r);
  const Eigen::VectorXd expected2 = H.llt().solve(rhs);
  for (std::size_t j = 0; j < n; ++j) EXPECT_LT((r[j] - expected2.segment<6>(6 * j)).norm(), 1e-9);

  // An indefinite matrix is reported, naming a column.
  fill(-100.0);
  const Result<std::size_t> bad = chol.Factorize(0, {});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("not positive definite"), std::string_view::npos);
}

TEST(BlockCholesky, CapacityOverflowIsAnError) {
  std::vector<std::byte> memory(BlockCholesky::RequiredBytes(10, 5, 20));
  alloc::Arena arena(memory);
  BlockCholesky chol;
  ASSERT_TRUE(chol.Init(arena, 10, 5, 20).ok());
  std::vector<std::pair<std::uint32_t, std::uint32_t>> dense;
  for (std::uint32_t i = 1; i < 6; ++i) {
    for (std::uint32_t j = 0; j < i; ++j) dense.emplace_back(i, j);
  }
  EXPECT_EQ(chol.Analyze(6, dense).code(), ErrorCode::kCapacityExceeded) << "more than 20 entries";
  dense.resize(15);
  const Status s = chol.Analyze(6, dense);
  EXPECT_EQ(s.code(), ErrorCode::kCapacityExceeded) << "15 blocks of L > 5";
  EXPECT_EQ(chol.Analyze(11, {}).code(), ErrorCode::kCapacityExceeded) << "11 columns > 10";
}

// A 3D graph: a noisy random walk with odometry, ZPR and a few loop closures.
void BuildWalk(PoseGraph& g, std::size_t n, std::mt19937& rng, bool loops) {
  std::normal_distribution<double> noise(0, 0.05);
  Pose3 truth = Pose3::Identity();
  std::vector<Pose3> truths;
  const Vec3 psi(4.14e-3, 4.14e-3, 2.7e-5), phi(1e-5, 1e-8, 1e-8);
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) {
      truth = Pose3{FromEulerZYX(0.01 * noise(rng), 0.01 * noise(rng),
                                 geometry::ToEulerZYX(truth.R).yaw_rad + 0.3),
                    truth.t + Vec3(std::cos(0.3 * static_cast<double>(i)),
                                   std::sin(0.3 * static_cast<double>(i)), 0.1 * noise(rng))};
    }
    truths.push_back(truth);
    Pose3 init = truth;
    init.t += Vec3(noise(rng), noise(rng), noise(rng));
    ASSERT_TRUE(g.AddVariable(init).ok());
    if (i == 0) {
      Vec6 var;
      var << 1e-6, 1e-6, 1e-6, 1e-8, 1e-8, 1e-8;
      ASSERT_TRUE(g.AddFactor(*MakePrior(0, truth, var)).ok());
    } else {
      Vec3 u = geometry::RelativeXYH(truths[i - 1], truth);
      u += Vec3(noise(rng) * 0.06, noise(rng) * 0.06, noise(rng) * 0.005);
      ASSERT_TRUE(g.AddFactor(*MakeOdometryXYH(static_cast<std::uint32_t>(i - 1),
                                               static_cast<std::uint32_t>(i), u, psi))
                      .ok());
    }
    ASSERT_TRUE(g.AddFactor(*MakeAbsoluteZPR(static_cast<std::uint32_t>(i),
                                             geometry::AbsoluteZPR(truth), phi))
                    .ok());
    if (loops && i >= 8 && i % 4 == 0) {
      const std::size_t j = i - 7;
      const Vec3 l = geometry::RelativeXYH(truths[j], truth);
      ASSERT_TRUE(
          g.AddFactor(*MakeLoopXYH(static_cast<std::uint32_t>(j), static_cast<std::uint32_t>(i), l,
                                   Mat3(Vec3(1e-3, 1e-3, 1e-4).asDiagonal())))
              .ok());
    }
  }
}

TEST(Solver, GaussNewtonAndLevenbergMarquardtReachTheSameOptimum) {
  std::vector<double> chi2;
  std::vector<std::vector<Pose3>> poses;
  for (auto method :
       {SolverOptions::Method::kGaussNewton, SolverOptions::Method::kLevenbergMarquardt}) {
    std::mt19937 rng(31);
    Problem p(60, 200);
    BuildWalk(p.graph, 40, rng, true);
    SolverOptions o;
    o.method = method;
    const Result<SolveSummary> s = p.solver.Optimize(p.graph, o);
    ASSERT_TRUE(s.ok()) << s.status().message();
    EXPECT_TRUE(s->converged);
    EXPECT_LT(s->final_chi2, s->initial_chi2);
    EXPECT_NEAR(s->final_chi2, p.graph.Chi2(), 1e-9 * s->final_chi2);
    // At the optimum the gradient vanishes: a further solve moves nothing.
    const Result<SolveSummary> again = p.solver.Optimize(p.graph, o);
    ASSERT_TRUE(again.ok());
    EXPECT_NEAR(again->final_chi2, s->final_chi2, 1e-9 * s->final_chi2);
    chi2.push_back(s->final_chi2);
    poses.emplace_back();
    for (std::uint32_t v = 0; v < p.graph.num_variables(); ++v)
      poses.back().push_back(p.graph.value(v));
  }
  EXPECT_NEAR(chi2[0], chi2[1], 1e-9 * chi2[0]);
  for (std::size_t v = 0; v < poses[0].size(); ++v) {
    EXPECT_LT((poses[0][v].t - poses[1][v].t).norm(), 1e-7) << v;
    EXPECT_LT((poses[0][v].R - poses[1][v].R).norm(), 1e-7) << v;
  }
}

TEST(Solver, MarginalsEqualTheDenseInverse) {
  std::mt19937 rng(32);
  Problem p(30, 100);
  BuildWalk(p.graph, 20, rng, true);
  ASSERT_TRUE(p.solver.Optimize(p.graph, {}).ok());
  const Eigen::MatrixXd cov = DenseInformation(p.graph).inverse();
  for (std::uint32_t v : {0u, 5u, 13u, 19u}) {
    const Result<Mat6> m = p.solver.Marginal(v);
    ASSERT_TRUE(m.ok());
    const Mat6 expected = cov.block<6, 6>(6 * v, 6 * v);
    EXPECT_LT((*m - expected).norm(), 1e-9 * expected.norm()) << "variable " << v;
  }
  const Result<Eigen::Matrix<double, 12, 12>> j = p.solver.JointMarginal(4, 17);
  ASSERT_TRUE(j.ok());
  Eigen::Matrix<double, 12, 12> expected;
  expected << cov.block<6, 6>(24, 24), cov.block<6, 6>(24, 102), cov.block<6, 6>(102, 24),
      cov.block<6, 6>(102, 102);
  EXPECT_LT((*j - expected).norm(), 1e-9 * expected.norm());
  EXPECT_EQ(p.solver.Position(19), 19) << "the newest pose is eliminated last";
}

TEST(Solver, PlanarCovarianceMatchesTheHandDerivation) {
  // Pose 0 with a prior of variances (σx², σy², σψ²) on XYH; pose 1 one odometry step of
  // u = (L, 0, 0) later with Ψ = (ψx, ψy, ψψ). Both at zero depth and level, ZPR very tight.
  // First-order propagation x1 = x0 ⊕ u gives
  //   Σ1 = [[σx² + ψx, 0, 0], [0, σy² + L² σψ² + ψy, L σψ²], [0, L σψ², σψ² + ψψ]].
  const double sx = 0.04, sy = 0.09, sp = 0.01, L = 2.0;
  const Vec3 psi(0.02, 0.03, 0.005);
  Problem p(2, 4);
  ASSERT_TRUE(p.graph.AddVariable(Pose3::Identity()).ok());
  ASSERT_TRUE(p.graph.AddVariable(Pose3{Mat3::Identity(), Vec3(L, 0, 0)}).ok());
  Vec6 prior_var;
  prior_var << sx, sy, 1e-10, 1e-10, 1e-10, sp;
  ASSERT_TRUE(p.graph.AddFactor(*MakePrior(0, Pose3::Identity(), prior_var)).ok());
  ASSERT_TRUE(p.graph.AddFactor(*MakeOdometryXYH(0, 1, Vec3(L, 0, 0), psi)).ok());
  ASSERT_TRUE(p.graph.AddFactor(*MakeAbsoluteZPR(1, Vec3::Zero(), Vec3(1e-10, 1e-10, 1e-10))).ok());
  ASSERT_TRUE(p.solver.Optimize(p.graph, {}).ok());
  const Result<Mat6> m1 = p.solver.Marginal(1);
  ASSERT_TRUE(m1.ok());
  const Mat3 s1 = WorldXYHCovariance(p.graph.value(1), *m1);
  Mat3 expected;
  expected << sx + psi.x(), 0, 0, 0, sy + L * L * sp + psi.y(), L * sp, 0, L * sp, sp + psi.z();
  EXPECT_LT((s1 - expected).cwiseAbs().maxCoeff(), 1e-8) << s1;
  EXPECT_NEAR(DOptimality(s1), std::cbrt(expected.determinant()), 1e-9);
  EXPECT_NEAR(UncertaintyRatio(s1, 0.1), std::cbrt(expected.determinant()) / 0.1, 1e-8);
}

TEST(Solver, FixedVariablesDoNotMove) {
  std::mt19937 rng(33);
  Problem p(10, 40);
  ASSERT_TRUE(p.graph.AddVariable(Pose3::Identity(), /*fixed=*/true).ok());
  ASSERT_TRUE(p.graph.AddVariable(Pose3{Mat3::Identity(), Vec3(1.3, 0.2, 0)}).ok());
  Mat6 info = Mat6::Identity();
  ASSERT_TRUE(
      p.graph.AddFactor(*MakeBetween(0, 1, Pose3{Mat3::Identity(), Vec3(1, 0, 0)}, info)).ok());
  ASSERT_TRUE(p.solver.Optimize(p.graph, {}).ok());
  EXPECT_LT(p.graph.value(0).t.norm(), 1e-15);
  EXPECT_LT((p.graph.value(1).t - Vec3(1, 0, 0)).norm(), 1e-9);
  EXPECT_FALSE(p.solver.Marginal(0).ok()) << "a fixed variable has no marginal";
}

TEST(Solver, IncrementalEqualsBatchOnAWalkWithLoops) {
  std::mt19937 rng(34);
  Problem batch(80, 300), inc(80, 300);
  BuildWalk(batch.graph, 60, rng, true);
  ASSERT_TRUE(batch.solver.Optimize(batch.graph, {}).ok());
  // Feed the same variables and factors one pose at a time.
  IncrementalOptions o;
  o.batch_interval = 0;
  std::size_t next_factor = 0;
  for (std::uint32_t v = 0; v < 60; ++v) {
    ASSERT_TRUE(inc.graph.AddVariable(v == 0 ? batch.graph.value(0) : inc.graph.value(v - 1)).ok());
    // Initial guess of the new pose: the previous estimate (a poor one, on purpose).
    while (next_factor < batch.graph.num_factors()) {
      const Factor& f = batch.graph.factor(next_factor);
      if (std::max(f.a, f.b) > v) break;
      ASSERT_TRUE(inc.graph.AddFactor(f).ok());
      ++next_factor;
    }
    const Result<UpdateSummary> u = inc.solver.Update(inc.graph, o);
    ASSERT_TRUE(u.ok()) << u.status().message();
  }
  EXPECT_NEAR(inc.graph.Chi2(), batch.graph.Chi2(), 1e-6 * batch.graph.Chi2());
  const Result<Mat6> mi = inc.solver.Marginal(59), mb = batch.solver.Marginal(59);
  ASSERT_TRUE(mi.ok() && mb.ok());
  EXPECT_LT((*mi - *mb).norm(), 1e-4 * mb->norm());
}

TEST(Solver, CapacityErrorsAreValues) {
  Problem p(2, 1);
  ASSERT_TRUE(p.graph.AddVariable(Pose3::Identity()).ok());
  ASSERT_TRUE(p.graph.AddVariable(Pose3::Identity()).ok());
  EXPECT_EQ(p.graph.AddVariable(Pose3::Identity()).status().code(), ErrorCode::kCapacityExceeded);
  ASSERT_TRUE(p.graph.AddFactor(*MakeOdometryXYH(0, 1, Vec3::Zero(), Vec3::Ones())).ok());
  EXPECT_EQ(p.graph.AddFactor(*MakeOdometryXYH(0, 1, Vec3::Zero(), Vec3::Ones())).code(),
            ErrorCode::kCapacityExceeded);
  EXPECT_EQ(p.graph.VariableStats().overflows, 1u);
  EXPECT_EQ(p.graph.FactorStats().overflows, 1u);
  Problem q(4, 4);
  ASSERT_TRUE(q.graph.AddVariable(Pose3::Identity()).ok());
  EXPECT_EQ(q.graph.AddFactor(*MakeOdometryXYH(0, 3, Vec3::Zero(), Vec3::Ones())).code(),
            ErrorCode::kNotFound);
}

TEST(Solver, UnderconstrainedGraphIsAnErrorNotACrash) {
  Problem p(3, 3);
  ASSERT_TRUE(p.graph.AddVariable(Pose3::Identity()).ok());
  ASSERT_TRUE(p.graph.AddVariable(Pose3::Identity()).ok());
  ASSERT_TRUE(p.graph.AddFactor(*MakeOdometryXYH(0, 1, Vec3::Zero(), Vec3::Ones())).ok());
  SolverOptions o;
  o.method = SolverOptions::Method::kGaussNewton;
  const Result<SolveSummary> s = p.solver.Optimize(p.graph, o);
  EXPECT_FALSE(s.ok()) << "XYH alone leaves z, pitch and roll free";
}

TEST(VirtualOdometry, EqualsABatchSolveWithTheVirtualNodesAdded) {
  std::mt19937 rng(35);
  Problem p(40, 150);
  BuildWalk(p.graph, 20, rng, true);
  ASSERT_TRUE(p.solver.Optimize(p.graph, {}).ok());
  const std::uint32_t r = 19;
  const Result<Mat6> sigma_r = p.solver.Marginal(r);
  ASSERT_TRUE(sigma_r.ok());
  VirtualOdometryModel model;
  model.odometry_xyh_variance = Vec3(4.14e-3, 4.14e-3, 2.7e-5);
  model.absolute_zpr_variance = Vec3(1e-5, 1e-8, 1e-8);
  // A 20-node path that wanders off and turns.
  std::vector<Pose3> path;
  Pose3 x = p.graph.value(r);
  for (int i = 0; i < 20; ++i) {
    x = Pose3{FromEulerZYX(0.02, -0.01, geometry::ToEulerZYX(x.R).yaw_rad + 0.2),
              x.t + Vec3(0.8 * std::cos(0.2 * i), 0.8 * std::sin(0.2 * i), 0.05)};
    path.push_back(x);
  }
  const Result<VirtualOdometryResult> prop =
      PropagateVirtualOdometry(p.graph.value(r), *sigma_r, path, model);
  ASSERT_TRUE(prop.ok()) << prop.status().message();

  // The same nodes and factors added to the real graph, then a batch solve.
  std::uint32_t prev = r;
  Pose3 prev_pose = p.graph.value(r);
  for (const Pose3& v : path) {
    const auto id = p.graph.AddVariable(v);
    ASSERT_TRUE(id.ok());
    ASSERT_TRUE(p.graph
                    .AddFactor(*MakeOdometryXYH(prev, *id, geometry::RelativeXYH(prev_pose, v),
                                                VirtualOdometryVariance(prev_pose, v, model)))
                    .ok());
    ASSERT_TRUE(
        p.graph
            .AddFactor(*MakeAbsoluteZPR(*id, geometry::AbsoluteZPR(v), model.absolute_zpr_variance))
            .ok());
    prev = *id;
    prev_pose = v;
  }
  ASSERT_TRUE(p.solver.Optimize(p.graph, {}).ok());
  const Result<Mat6> batch = p.solver.Marginal(prev);
  ASSERT_TRUE(batch.ok());
  EXPECT_LT((prop->covariance - *batch).norm(), 1e-9 * batch->norm());
  EXPECT_NEAR(prop->d_opt, DOptimality(WorldXYHCovariance(path.back(), *batch)),
              1e-9 * prop->d_opt);
  EXPECT_GT(prop->d_opt, DOptimality(WorldXYHCovariance(p.graph.value(r), *sigma_r)))
      << "uncertainty grows along a path without loop closures";
}

TEST(VirtualOdometry, PropagationDoesNotAllocate) {
  const Mat6 sigma = 1e-3 * Mat6::Identity();
  std::vector<Pose3> path(20);
  for (int i = 0; i < 20; ++i) path[static_cast<std::size_t>(i)].t = Vec3(0.5 * i, 0, 1);
  VirtualOdometryModel model;
  model.odometry_xyh_variance = Vec3(4.14e-3, 4.14e-3, 2.7e-5);
  model.absolute_zpr_variance = Vec3(1e-5, 1e-8, 1e-8);
  glossy::testing::ScopedNoAllocation guard("virtual odometry");
  const Result<VirtualOdometryResult> r =
      PropagateVirtualOdometry(Pose3::Identity(), sigma, path, model);
  EXPECT_TRUE(r.ok());
}

}  // namespace
}  // namespace glossy::slam
