// SPDX-License-Identifier: MIT
#include "slam/factors.hpp"

#include <gtest/gtest.h>

#include <random>

namespace glossy::slam {
namespace {

using geometry::ExpSO3;
using geometry::FromEulerZYX;

Pose3 RandomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return {FromEulerZYX(0.5 * u(rng), 0.5 * u(rng), 3.0 * u(rng)),
          Vec3(5 * u(rng), 5 * u(rng), 2 * u(rng))};
}

Mat6 RandomInformation(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Mat6 A;
  for (int i = 0; i < 36; ++i) A.data()[i] = u(rng);
  return A * A.transpose() + Mat6::Identity();
}

// Checks the whitened Jacobians of `f` against central differences of the whitened residual
// (wrapping angle components consistently), to `tol`.
void ExpectJacobiansMatch(const Factor& f, const Pose3& xa, const Pose3& xb, double tol) {
  Linearization lin;
  Linearize(f, xa, xb, &lin);
  const Vec6 e0 = Residual(f, xa, xb);
  auto whitened = [&](const Pose3& a, const Pose3& b) {
    Vec6 e = Residual(f, a, b);
    // Keep angle residuals on the branch of e0 (they are wrapped to (−π, π]).
    for (int i = 0; i < 6; ++i) {
      if (std::abs(e[i] - e0[i]) > 3.0) e[i] += (e[i] < e0[i] ? 2 : -2) * std::numbers::pi;
    }
    return Vec6(f.sqrt_information * e);
  };
  constexpr double h = 1e-6;
  for (int side = 0; side < (IsUnary(f.type) ? 1 : 2); ++side) {
    Mat6 numeric;
    for (int k = 0; k < 6; ++k) {
      Vec6 d = Vec6::Zero();
      d[k] = h;
      const Vec6 plus = side == 0 ? whitened(xa.Retract(d), xb) : whitened(xa, xb.Retract(d));
      const Vec6 minus = side == 0 ? whitened(xa.Retract(-d), xb) : whitened(xa, xb.Retract(-d));
      numeric.col(k) = (plus - minus) / (2 * h);
    }
    const Mat6& analytic = side == 0 ? lin.J_a : lin.J_b;
    EXPECT_LT((numeric - analytic).cwiseAbs().maxCoeff(), tol)
        << "factor type " << static_cast<int>(f.type) << " side " << side << "\nnumeric\n"
        << numeric << "\nanalytic\n"
        << analytic;
  }
  EXPECT_NEAR(lin.error.squaredNorm(), FactorChi2(f, xa, xb), 1e-9 * (1 + lin.error.squaredNorm()));
}

TEST(Factors, EveryJacobianMatchesNumericalDifferentiation) {
  std::mt19937 rng(11);
  for (int i = 0; i < 40; ++i) {
    const Pose3 xa = RandomPose(rng), xb = RandomPose(rng), m = RandomPose(rng);
    Vec6 var;
    var << 0.1, 0.2, 0.3, 0.01, 0.02, 0.03;
    // The between-factor at a measurement near and far from the current relative pose.
    const Pose3 near = (xa.Inverse() * xb) * Pose3{ExpSO3(Vec3(0.05, -0.02, 0.1)), Vec3(0.1, 0, 0)};
    for (const Pose3& meas : {near, m}) {
      ExpectJacobiansMatch(*MakeBetween(0, 1, meas, RandomInformation(rng)), xa, xb, 1e-6);
    }
    ExpectJacobiansMatch(*MakePrior(0, m, var), xa, xb, 1e-6);
    ExpectJacobiansMatch(*MakeOdometryXYH(0, 1, Vec3(0.5, -0.2, 0.3), var.head<3>()), xa, xb, 1e-6);
    ExpectJacobiansMatch(*MakeAbsoluteZPR(0, Vec3(1.0, 0.05, -0.02), var.tail<3>()), xa, xb, 1e-6);
    const Mat3 gamma = RandomInformation(rng).topLeftCorner<3, 3>() * 0.01;
    ExpectJacobiansMatch(*MakeLoopXYH(0, 1, Vec3(-0.3, 0.8, -2.9), gamma), xa, xb, 1e-6);
  }
}

TEST(Factors, BetweenResidualIsTheReferenceDefinition) {
  // e = [t_ab − t̃; 2 vec(q̃⁻¹ q_ab)] as in the reference optima's objective.
  std::mt19937 rng(12);
  const Pose3 xa = RandomPose(rng), xb = RandomPose(rng), m = RandomPose(rng);
  const Result<Factor> f = MakeBetween(0, 1, m, Mat6::Identity());
  ASSERT_TRUE(f.ok());
  const Pose3 ab = xa.Inverse() * xb;
  Eigen::Quaterniond dq = m.Quaternion().conjugate() * ab.Quaternion();
  const Vec6 e = Residual(*f, xa, xb);
  EXPECT_LT((e.head<3>() - (ab.t - m.t)).norm(), 1e-12);
  EXPECT_LT((e.tail<3>().cwiseAbs() - (2.0 * dq.vec()).cwiseAbs()).norm(), 1e-12);
  EXPECT_NEAR(FactorChi2(*f, xa, xb), e.squaredNorm(), 1e-12);
}

TEST(Factors, BadNoiseIsRefused) {
  Mat6 not_pd = Mat6::Identity();
  not_pd(3, 3) = -1;
  EXPECT_FALSE(MakeBetween(0, 1, Pose3::Identity(), not_pd).ok());
  Mat6 asym = Mat6::Identity();
  asym(0, 1) = 0.5;
  EXPECT_FALSE(MakeBetween(0, 1, Pose3::Identity(), asym).ok());
  Mat6 nan = Mat6::Identity();
  nan(2, 2) = std::nan("");
  EXPECT_FALSE(MakeBetween(0, 1, Pose3::Identity(), nan).ok());
  EXPECT_FALSE(MakeOdometryXYH(0, 1, Vec3::Zero(), Vec3(1, 0, 1)).ok());
  EXPECT_FALSE(MakeAbsoluteZPR(0, Vec3::Zero(), Vec3(1, 1, -1)).ok());
  EXPECT_FALSE(MakeLoopXYH(0, 1, Vec3::Zero(), -Mat3::Identity()).ok());
  EXPECT_FALSE(MakeOdometryXYH(2, 2, Vec3::Zero(), Vec3::Ones()).ok()) << "self-loop";
}

}  // namespace
}  // namespace glossy::slam
