// SPDX-License-Identifier: MIT
#include "geometry/se3.hpp"

#include <Eigen/SVD>
#include <cmath>
#include <numbers>

namespace glossy::geometry {
namespace {

constexpr double kSmallAngle = 1e-8;

}  // namespace

Mat3 Hat(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Mat3 ExpSO3(const Vec3& phi) {
  const double theta2 = phi.squaredNorm();
  const Mat3 W = Hat(phi);
  if (theta2 < kSmallAngle * kSmallAngle) {
    return Mat3::Identity() + W + 0.5 * W * W;
  }
  const double theta = std::sqrt(theta2);
  return Mat3::Identity() + (std::sin(theta) / theta) * W +
         ((1.0 - std::cos(theta)) / theta2) * W * W;
}

Vec3 LogSO3(const Mat3& R) {
  const double cos_theta = std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0);
  const Vec3 axis_sin(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));  // 2 sinθ â
  if (cos_theta > 1.0 - 1e-10) {
    // θ ≈ 0: sinθ/θ ≈ 1 − θ²/6.
    return 0.5 * axis_sin;
  }
  const double theta = std::acos(cos_theta);
  if (cos_theta < -0.99) {
    // θ ≈ π: the antisymmetric part vanishes; take the axis from the symmetric part,
    // R + I = 2 â âᵀ (1 − cosθ)/... use the largest diagonal entry for stability.
    const Mat3 S = 0.5 * (R + R.transpose()) - cos_theta * Mat3::Identity();  // (1−c) â âᵀ
    int k = 0;
    S.diagonal().maxCoeff(&k);
    Vec3 a = S.col(k) / std::sqrt(std::max(S(k, k), 1e-300));
    a.normalize();
    // Fix the sign with the (small) antisymmetric part, then use the exact angle.
    if (a.dot(axis_sin) < 0) a = -a;
    const double sin_theta = 0.5 * axis_sin.norm();
    const double exact = std::atan2(sin_theta, cos_theta);
    return exact * a;
  }
  return (theta / (2.0 * std::sin(theta))) * axis_sin;
}

Mat3 RightJacobianSO3(const Vec3& phi) {
  const double theta2 = phi.squaredNorm();
  const Mat3 W = Hat(phi);
  if (theta2 < 1e-10) return Mat3::Identity() - 0.5 * W + (1.0 / 6.0) * W * W;
  const double theta = std::sqrt(theta2);
  return Mat3::Identity() - ((1.0 - std::cos(theta)) / theta2) * W +
         ((theta - std::sin(theta)) / (theta2 * theta)) * W * W;
}

Mat3 RightJacobianInverseSO3(const Vec3& phi) {
  const double theta2 = phi.squaredNorm();
  const Mat3 W = Hat(phi);
  if (theta2 < 1e-10) return Mat3::Identity() + 0.5 * W + (1.0 / 12.0) * W * W;
  const double theta = std::sqrt(theta2);
  return Mat3::Identity() + 0.5 * W +
         (1.0 / theta2 - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta))) * W * W;
}

Mat3 ProjectToSO3(const Mat3& M) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

Pose3 Pose3::FromQuaternion(const Eigen::Quaterniond& q, const Vec3& t) {
  return {q.normalized().toRotationMatrix(), t};
}

Eigen::Quaterniond Pose3::Quaternion() const {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

Pose3 Pose3::Retract(const Vec6& delta) const {
  return {R * ExpSO3(delta.tail<3>()), t + delta.head<3>()};
}

Vec6 Pose3::LocalCoordinates(const Pose3& other) const {
  Vec6 d;
  d.head<3>() = other.t - t;
  d.tail<3>() = LogSO3(R.transpose() * other.R);
  return d;
}

Pose3 ExpSE3(const Vec6& xi) {
  const Vec3 rho = xi.head<3>();
  const Vec3 phi = xi.tail<3>();
  // t = V ρ with V the left Jacobian of SO(3) = Jr(−φ).
  return {ExpSO3(phi), RightJacobianSO3(-phi) * rho};
}

Vec6 LogSE3(const Pose3& T) {
  const Vec3 phi = LogSO3(T.R);
  Vec6 xi;
  xi.tail<3>() = phi;
  xi.head<3>() = RightJacobianInverseSO3(-phi) * T.t;
  return xi;
}

EulerZYX ToEulerZYX(const Mat3& R) {
  EulerZYX e;
  e.pitch_rad = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  e.roll_rad = std::atan2(R(2, 1), R(2, 2));
  e.yaw_rad = std::atan2(R(1, 0), R(0, 0));
  return e;
}

Mat3 FromEulerZYX(double roll_rad, double pitch_rad, double yaw_rad) {
  return (Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch_rad, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Vec3::UnitX()))
      .toRotationMatrix();
}

Mat3 EulerZYXJacobian(const Mat3& R) {
  const EulerZYX e = ToEulerZYX(R);
  const double sr = std::sin(e.roll_rad), cr = std::cos(e.roll_rad);
  const double cp = std::cos(e.pitch_rad), tp = std::tan(e.pitch_rad);
  Mat3 J;
  J << 1, sr * tp, cr * tp,  //
      0, cr, -sr,            //
      0, sr / cp, cr / cp;
  return J;
}

double WrapAngle(double a_rad) {
  constexpr double kPi = std::numbers::pi;
  double a = std::fmod(a_rad + kPi, 2.0 * kPi);
  if (a <= 0) a += 2.0 * kPi;
  return a - kPi;
}

}  // namespace glossy::geometry
