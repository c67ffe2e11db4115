// SPDX-License-Identifier: MIT
#include "geometry/projections.hpp"

#include <cmath>

namespace glossy::geometry {

Vec3 RelativeXYH(const Pose3& a, const Pose3& b) { return RelativeXYH(a, b, nullptr, nullptr); }

Vec3 RelativeXYH(const Pose3& a, const Pose3& b, Mat36* J_a, Mat36* J_b) {
  const double yaw_a = ToEulerZYX(a.R).yaw_rad;
  const double yaw_b = ToEulerZYX(b.R).yaw_rad;
  const double c = std::cos(yaw_a), s = std::sin(yaw_a);
  const Vec3 d = b.t - a.t;
  const Vec3 u(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), WrapAngle(yaw_b - yaw_a));
  if (J_a != nullptr || J_b != nullptr) {
    Eigen::Matrix<double, 3, 3> dt;  // du / d(t_b) = −du / d(t_a)
    dt << c, s, 0, -s, c, 0, 0, 0, 0;
    if (J_a != nullptr) {
      const Eigen::RowVector3d yaw_row = EulerZYXJacobian(a.R).row(2);
      J_a->leftCols<3>() = -dt;
      J_a->rightCols<3>() = Vec3(u.y(), -u.x(), -1.0) * yaw_row;
    }
    if (J_b != nullptr) {
      const Eigen::RowVector3d yaw_row = EulerZYXJacobian(b.R).row(2);
      J_b->leftCols<3>() = dt;
      J_b->rightCols<3>() = Vec3(0, 0, 1.0) * yaw_row;
    }
  }
  return u;
}

Vec3 AbsoluteZPR(const Pose3& x) { return AbsoluteZPR(x, nullptr); }

Vec3 AbsoluteZPR(const Pose3& x, Mat36* J) {
  const EulerZYX e = ToEulerZYX(x.R);
  if (J != nullptr) {
    const Mat3 E = EulerZYXJacobian(x.R);
    J->setZero();
    (*J)(0, 2) = 1.0;
    J->block<1, 3>(1, 3) = E.row(1);  // pitch
    J->block<1, 3>(2, 3) = E.row(0);  // roll
  }
  return {x.t.z(), e.pitch_rad, e.roll_rad};
}

Vec3 WorldXYH(const Pose3& x) { return {x.t.x(), x.t.y(), ToEulerZYX(x.R).yaw_rad}; }

Mat36 WorldXYHJacobian(const Pose3& x) {
  Mat36 J = Mat36::Zero();
  J(0, 0) = 1.0;
  J(1, 1) = 1.0;
  J.block<1, 3>(2, 3) = EulerZYXJacobian(x.R).row(2);
  return J;
}

}  // namespace glossy::geometry
