// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>

#include "geometry/se3.hpp"

namespace glossy::geometry {

using Mat36 = Eigen::Matrix<double, 3, 6>;

/// The XYH motion from pose a to pose b (Eq. 3's U(x_{i−1}, x_i) and L(x_i, x_k)): the
/// horizontal displacement expressed in a's heading frame (rotated by a's yaw only), and the
/// yaw change wrapped to (−π, π]. It depends on x, y and yaw of both poses and nothing else,
/// so XYH and ZPR factors partition the six degrees of freedom.
Vec3 RelativeXYH(const Pose3& a, const Pose3& b);

/// RelativeXYH with its Jacobians with respect to the retraction of a and of b (3 × 6 each).
Vec3 RelativeXYH(const Pose3& a, const Pose3& b, Mat36* J_a, Mat36* J_b);

/// Z (depth), pitch and roll of a pose (Eq. 3's V(x_i)), the absolutely observed part.
Vec3 AbsoluteZPR(const Pose3& x);

/// AbsoluteZPR with its Jacobian with respect to the retraction of x.
Vec3 AbsoluteZPR(const Pose3& x, Mat36* J);

/// World-frame x, y and yaw of a pose.
Vec3 WorldXYH(const Pose3& x);

/// d WorldXYH / dδ: maps the 6 × 6 tangent covariance of a pose to the world-frame XYH 3 × 3
/// covariance Σ_r = J P Jᵀ (Eq. 4).
Mat36 WorldXYHJacobian(const Pose3& x);

}  // namespace glossy::geometry
