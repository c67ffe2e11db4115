// SPDX-License-Identifier: MIT
#include "slam/uncertainty.hpp"

#include <Eigen/LU>
#include <cmath>

namespace glossy::slam {

Mat3 WorldXYHCovariance(const Pose3& x, const Mat6& tangent_covariance) {
  const geometry::Mat36 J = geometry::WorldXYHJacobian(x);
  return J * tangent_covariance * J.transpose();
}

double DOptimality(const Mat3& covariance) {
  const double det = covariance.determinant();
  return det > 0 ? std::cbrt(det) : 0.0;
}

double UncertaintyRatio(const Mat3& covariance, double allowed_d_opt) {
  return DOptimality(covariance) / allowed_d_opt;
}

Vec3 VirtualOdometryVariance(const Pose3& a, const Pose3& b, const VirtualOdometryModel& model) {
  // Time the edge takes at the virtual velocity, as a fraction of the submap duration Ψ covers.
  // A zero-length edge still gets a tiny variance so that the factor stays well defined.
  const double fraction =
      (b.t - a.t).norm() / model.virtual_velocity_mps / model.reference_duration_s;
  return std::max(fraction, 1e-9) * model.odometry_xyh_variance;
}

Result<VirtualOdometryResult> PropagateVirtualOdometry(const Pose3& x_r, const Mat6& sigma_r,
                                                       std::span<const Pose3> path,
                                                       const VirtualOdometryModel& model) {
  if (path.empty()) {
    return Status::Error(ErrorCode::kInvalidArgument, "virtual odometry: empty path");
  }
  if (!(model.virtual_velocity_mps > 0) || !(model.reference_duration_s > 0) ||
      !(model.odometry_xyh_variance.array() > 0).all() ||
      !(model.absolute_zpr_variance.array() > 0).all()) {
    return Status::Error(ErrorCode::kInvalidArgument,
                         "virtual odometry: velocity, duration and variances must be positive");
  }
  // Each virtual node v is fixed by z = [XYH(prev, v); ZPR(v)] with Jacobians J_prev (zero in
  // the ZPR rows) and J_v (square): Σ_v = J_v⁻¹ (J_prev Σ_prev J_prevᵀ + Q) J_v⁻ᵀ.
  Mat6 sigma = sigma_r;
  Pose3 prev = x_r;
  for (const Pose3& v : path) {
    geometry::Mat36 A, B, C;
    geometry::RelativeXYH(prev, v, &A, &B);
    geometry::AbsoluteZPR(v, &C);
    Mat6 J_prev = Mat6::Zero();
    J_prev.topRows<3>() = A;
    Mat6 J_v;
    J_v.topRows<3>() = B;
    J_v.bottomRows<3>() = C;
    Mat6 Q = Mat6::Zero();
    Q.diagonal().head<3>() = VirtualOdometryVariance(prev, v, model);
    Q.diagonal().tail<3>() = model.absolute_zpr_variance;
    const Eigen::PartialPivLU<Mat6> lu(J_v);
    if (!(std::abs(lu.determinant()) > 1e-12)) {
      return Status::Error(ErrorCode::kInvalidArgument,
                           "virtual odometry: node attitude makes the factors degenerate");
    }
    const Mat6 Jinv = lu.inverse();
    const Mat6 S = J_prev * sigma * J_prev.transpose() + Q;
    sigma = Jinv * S * Jinv.transpose();
    sigma = 0.5 * (sigma + sigma.transpose()).eval();
    prev = v;
  }
  VirtualOdometryResult r;
  r.covariance = sigma;
  r.xyh_covariance = WorldXYHCovariance(prev, sigma);
  r.d_opt = DOptimality(r.xyh_covariance);
  return r;
}

}  // namespace glossy::slam
