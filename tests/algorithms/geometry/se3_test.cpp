// SPDX-License-Identifier: MIT
#include "geometry/se3.hpp"

#include <gtest/gtest.h>

#include <numbers>
#include <random>
#include <unsupported/Eigen/MatrixFunctions>

#include "geometry/projections.hpp"

namespace glossy::geometry {
namespace {

constexpr double kPi = std::numbers::pi;

Vec3 RandomVec(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return {u(rng), u(rng), u(rng)};
}

Pose3 RandomPose(std::mt19937& rng) { return {ExpSO3(RandomVec(rng, 2.0)), RandomVec(rng, 5.0)}; }

// Central-difference derivative of f(x.Retract(δ)) at δ = 0 (columns: the 6 tangent axes).
template <int M, class F>
Eigen::Matrix<double, M, 6> NumericJacobian(const Pose3& x, F f) {
  constexpr double h = 1e-6;
  Eigen::Matrix<double, M, 6> J;
  for (int k = 0; k < 6; ++k) {
    Vec6 d = Vec6::Zero();
    d[k] = h;
    J.col(k) = (f(x.Retract(d)) - f(x.Retract(-d))) / (2 * h);
  }
  return J;
}

TEST(SO3, ExpMatchesTheMatrixExponential) {
  std::mt19937 rng(1);
  for (int i = 0; i < 50; ++i) {
    const Vec3 phi = RandomVec(rng, 3.0);
    const Mat3 expected = Hat(phi).exp();
    EXPECT_LT((ExpSO3(phi) - expected).norm(), 1e-12);
  }
  EXPECT_LT((ExpSO3(Vec3(1e-12, 0, 0)) - Mat3::Identity()).norm(), 1e-11);
}

TEST(SO3, LogInvertsExpIncludingNearPi) {
  std::mt19937 rng(2);
  for (int i = 0; i < 200; ++i) {
    Vec3 phi = RandomVec(rng, 1.0);
    phi *= (i % 4 == 0 ? kPi - 1e-7 : (i % 4 == 1 ? 1e-9 : 3.0)) / phi.norm();
    const Vec3 back = LogSO3(ExpSO3(phi));
    EXPECT_LT((ExpSO3(back) - ExpSO3(phi)).norm(), 1e-9) << phi.transpose();
    if (phi.norm() < kPi - 1e-6) {
      EXPECT_LT((back - phi).norm(), 1e-9);
    }
  }
  // Exactly π: either sign of the axis is right.
  const Vec3 half_turn = LogSO3(ExpSO3(Vec3(0, kPi, 0)));
  EXPECT_NEAR(half_turn.norm(), kPi, 1e-9);
  EXPECT_NEAR(std::abs(half_turn.y()), kPi, 1e-9);
}

TEST(SO3, RightJacobianAndItsInverse) {
  std::mt19937 rng(3);
  for (int i = 0; i < 20; ++i) {
    const Vec3 phi = RandomVec(rng, 2.0);
    const Mat3 Jr = RightJacobianSO3(phi);
    EXPECT_LT((Jr * RightJacobianInverseSO3(phi) - Mat3::Identity()).norm(), 1e-10);
    // Exp(φ + d) ≈ Exp(φ) Exp(Jr d).
    constexpr double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Vec3 d = Vec3::Zero();
      d[k] = h;
      const Vec3 numeric = (LogSO3(ExpSO3(phi).transpose() * ExpSO3(phi + d)) -
                            LogSO3(ExpSO3(phi).transpose() * ExpSO3(phi - d))) /
                           (2 * h);
      EXPECT_LT((numeric - Jr.col(k)).norm(), 1e-6);
    }
  }
}

TEST(SE3, ExpMatchesTheMatrixExponentialOfTheTwist) {
  std::mt19937 rng(4);
  for (int i = 0; i < 30; ++i) {
    Vec6 xi;
    xi << RandomVec(rng, 3.0), RandomVec(rng, 2.5);
    Eigen::Matrix4d twist = Eigen::Matrix4d::Zero();
    twist.topLeftCorner<3, 3>() = Hat(xi.tail<3>());
    twist.topRightCorner<3, 1>() = xi.head<3>();
    const Eigen::Matrix4d expected = twist.exp();
    const Pose3 T = ExpSE3(xi);
    EXPECT_LT((T.R - expected.topLeftCorner<3, 3>()).norm(), 1e-10);
    EXPECT_LT((T.t - expected.topRightCorner<3, 1>()).norm(), 1e-10);
    if (xi.tail<3>().norm() < kPi) {
      EXPECT_LT((LogSE3(T) - xi).norm(), 1e-9);
    } else {  // beyond π the logarithm returns the equivalent twist on the principal branch
      const Pose3 back = ExpSE3(LogSE3(T));
      EXPECT_LT((back.R - T.R).norm() + (back.t - T.t).norm(), 1e-9);
    }
  }
}

TEST(SE3, CompositionInverseAndRetraction) {
  std::mt19937 rng(5);
  for (int i = 0; i < 20; ++i) {
    const Pose3 a = RandomPose(rng), b = RandomPose(rng);
    const Vec3 p = RandomVec(rng, 3.0);
    EXPECT_LT(((a * b).Transform(p) - a.Transform(b.Transform(p))).norm(), 1e-12);
    const Pose3 id = a * a.Inverse();
    EXPECT_LT((id.R - Mat3::Identity()).norm(), 1e-12);
    EXPECT_LT(id.t.norm(), 1e-12);
    Vec6 d;
    d << RandomVec(rng, 1.0), RandomVec(rng, 1.0);
    EXPECT_LT((a.LocalCoordinates(a.Retract(d)) - d).norm(), 1e-10);
    const Eigen::Quaterniond q = a.Quaternion();
    EXPECT_GE(q.w(), 0.0);
    EXPECT_LT((Pose3::FromQuaternion(q, a.t).R - a.R).norm(), 1e-12);
  }
}

TEST(Euler, RoundTripAndJacobian) {
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> angle(-3.0, 3.0), pitch(-1.4, 1.4);
  for (int i = 0; i < 50; ++i) {
    const double r = angle(rng), p = pitch(rng), y = angle(rng);
    const Mat3 R = FromEulerZYX(r, p, y);
    const EulerZYX e = ToEulerZYX(R);
    EXPECT_NEAR(e.roll_rad, r, 1e-12);
    EXPECT_NEAR(e.pitch_rad, p, 1e-12);
    EXPECT_NEAR(e.yaw_rad, y, 1e-12);
    const Pose3 x{R, Vec3::Zero()};
    const auto numeric = NumericJacobian<3>(x, [](const Pose3& q) {
      const EulerZYX a = ToEulerZYX(q.R);
      return Vec3(a.roll_rad, a.pitch_rad, a.yaw_rad);
    });
    EXPECT_LT((numeric.rightCols<3>() - EulerZYXJacobian(R)).norm(), 1e-6);
    EXPECT_LT(numeric.leftCols<3>().norm(), 1e-9);
  }
}

TEST(Angles, WrapIntoHalfOpenInterval) {
  EXPECT_NEAR(WrapAngle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(WrapAngle(-kPi), kPi, 1e-12);
  EXPECT_NEAR(WrapAngle(0.5), 0.5, 1e-15);
  EXPECT_NEAR(WrapAngle(-7.0), -7.0 + 2 * kPi, 1e-12);
}

TEST(Projections, RelativeXYHDefinitionAndJacobians) {
  // Hand case: a at the origin facing +y (yaw 90°), b one metre north (+x) and turned back.
  const Pose3 a{FromEulerZYX(0, 0, kPi / 2), Vec3::Zero()};
  const Pose3 b{FromEulerZYX(0, 0, 0), Vec3(1, 0, 0.7)};
  const Vec3 u = RelativeXYH(a, b);
  EXPECT_NEAR(u.x(), 0.0, 1e-12);   // north is to a's left...
  EXPECT_NEAR(u.y(), -1.0, 1e-12);  // ...i.e. −1 along its heading-frame y
  EXPECT_NEAR(u.z(), -kPi / 2, 1e-12);
  std::mt19937 rng(7);
  for (int i = 0; i < 50; ++i) {
    Pose3 p = RandomPose(rng), q = RandomPose(rng);
    p.R = FromEulerZYX(0.3 * std::sin(i), 0.4 * std::cos(i), 0.1 * i);
    Mat36 Ja, Jb;
    const Vec3 uu = RelativeXYH(p, q, &Ja, &Jb);
    auto wrap_near = [&](Vec3 v) {
      v.z() = uu.z() + WrapAngle(v.z() - uu.z());
      return v;
    };
    const auto na =
        NumericJacobian<3>(p, [&](const Pose3& x) { return wrap_near(RelativeXYH(x, q)); });
    const auto nb =
        NumericJacobian<3>(q, [&](const Pose3& x) { return wrap_near(RelativeXYH(p, x)); });
    EXPECT_LT((na - Ja).norm(), 1e-6);
    EXPECT_LT((nb - Jb).norm(), 1e-6);
  }
}

TEST(Projections, AbsoluteZPRAndWorldXYHJacobians) {
  std::mt19937 rng(8);
  for (int i = 0; i < 50; ++i) {
    Pose3 x = RandomPose(rng);
    x.R = FromEulerZYX(0.5 * std::sin(i), 0.6 * std::cos(i), 0.2 * i - 3);
    Mat36 J;
    const Vec3 v = AbsoluteZPR(x, &J);
    EXPECT_DOUBLE_EQ(v.x(), x.t.z());
    EXPECT_LT((NumericJacobian<3>(x, [](const Pose3& y) { return AbsoluteZPR(y); }) - J).norm(),
              1e-6);
    const Vec3 w = WorldXYH(x);
    const auto n = NumericJacobian<3>(x, [&](const Pose3& y) {
      Vec3 z = WorldXYH(y);
      z.z() = w.z() + WrapAngle(z.z() - w.z());
      return z;
    });
    EXPECT_LT((n - WorldXYHJacobian(x)).norm(), 1e-6);
  }
}

}  // namespace
}  // namespace glossy::geometry
