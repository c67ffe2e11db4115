// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace glossy::geometry {

using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;

/// The skew-symmetric matrix [v]× with [v]× w = v × w.
Mat3 Hat(const Vec3& v);

/// SO(3) exponential: the rotation by |phi| about phi/|phi| (Rodrigues).
Mat3 ExpSO3(const Vec3& phi);

/// SO(3) logarithm: the rotation vector of R, |phi| ≤ π; robust near 0 and π.
Vec3 LogSO3(const Mat3& R);

/// Right Jacobian of SO(3): Exp(phi + d) ≈ Exp(phi) Exp(Jr(phi) d).
Mat3 RightJacobianSO3(const Vec3& phi);

/// Inverse of the right Jacobian: Log(Exp(phi) Exp(d)) ≈ phi + Jr⁻¹(phi) d.
Mat3 RightJacobianInverseSO3(const Vec3& phi);

/// Projects a near-rotation matrix onto SO(3) (closest in Frobenius norm, det +1).
Mat3 ProjectToSO3(const Mat3& M);

/// A rigid transform x ↦ R x + t (an SE(3) element), e.g. a submap base pose in the world.
struct Pose3 {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();

  /// The identity transform.
  static Pose3 Identity() { return {}; }
  /// The transform with rotation `q` (normalised) and translation `t`.
  static Pose3 FromQuaternion(const Eigen::Quaterniond& q, const Vec3& t);

  /// Composition: (this * other)(x) = this(other(x)).
  Pose3 operator*(const Pose3& other) const { return {R * other.R, R * other.t + t}; }
  /// The inverse transform.
  Pose3 Inverse() const { return {R.transpose(), -(R.transpose() * t)}; }
  /// Applies the transform to a point.
  Vec3 Transform(const Vec3& p) const { return R * p + t; }
  /// The rotation as a unit quaternion with w ≥ 0.
  Eigen::Quaterniond Quaternion() const;

  /// The optimiser's retraction: t + δt (world frame) and R Exp(δφ) (body frame), δ = [δt; δφ].
  Pose3 Retract(const Vec6& delta) const;
  /// Inverse of Retract: the δ with this.Retract(δ) == other.
  Vec6 LocalCoordinates(const Pose3& other) const;
};

/// SE(3) exponential of ξ = [ρ; φ] (translation part first).
Pose3 ExpSE3(const Vec6& xi);

/// SE(3) logarithm, the inverse of ExpSE3, ξ = [ρ; φ].
Vec6 LogSE3(const Pose3& T);

/// Euler angles of the ZYX convention, R = Rz(yaw) Ry(pitch) Rx(roll).
struct EulerZYX {
  double roll_rad = 0;
  double pitch_rad = 0;
  double yaw_rad = 0;
};

/// The Euler angles of R (pitch in [-π/2, π/2], roll and yaw in (-π, π]).
EulerZYX ToEulerZYX(const Mat3& R);

/// The rotation Rz(yaw) Ry(pitch) Rx(roll).
Mat3 FromEulerZYX(double roll_rad, double pitch_rad, double yaw_rad);

/// d(roll, pitch, yaw) / dδφ for the body-frame perturbation R Exp(δφ), at `R`.
Mat3 EulerZYXJacobian(const Mat3& R);

/// Wraps an angle to (-π, π].
double WrapAngle(double a_rad);

}  // namespace glossy::geometry
