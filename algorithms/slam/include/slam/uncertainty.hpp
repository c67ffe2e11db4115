// SPDX-License-Identifier: MIT
#pragma once

#include <span>

#include "alloc/status.hpp"
#include "slam/factors.hpp"

namespace glossy::slam {

/// Σ_r: the world-frame XYH 3 × 3 block of a pose's 6 × 6 tangent covariance (Section IV-B).
Mat3 WorldXYHCovariance(const Pose3& x, const Mat6& tangent_covariance);

/// D-optimality D(Σ) = det(Σ)^(1/3) (Eq. 4); 0 for a singular or indefinite Σ.
double DOptimality(const Mat3& covariance);

/// U_r = D(Σ_r) / D(Σ_allow) (Eq. 5; Eq. 7 for a propagated Σ_k).
double UncertaintyRatio(const Mat3& covariance, double allowed_d_opt);

/// Noise model of virtual odometry (Fig. 6): the per-submap Ψ and Φ of Table III, and the
/// time a submap's odometry covers, so that Ψ scales with the time an edge takes at the
/// virtual velocity.
struct VirtualOdometryModel {
  Vec3 odometry_xyh_variance = Vec3::Zero();  ///< Ψ per `reference_duration_s`.
  Vec3 absolute_zpr_variance = Vec3::Zero();  ///< Φ (absolute: not scaled).
  double virtual_velocity_mps = 0.5;
  double reference_duration_s = 20.0;
};

/// Σ_k and what follows from it at the end of a virtual path.
struct VirtualOdometryResult {
  Mat6 covariance = Mat6::Zero();      ///< Tangent covariance of the last virtual node.
  Mat3 xyh_covariance = Mat3::Zero();  ///< World-frame XYH block.
  double d_opt = 0;                    ///< D(Σ_k).
};

/// Propagates the current pose's covariance `sigma_r` (tangent, at `x_r`) along `path`
/// (virtual nodes v_1 … v_n, Fig. 6): each node is tied to the one before by an XYH factor
/// with Ψ scaled by the edge's length over the virtual velocity, and has a ZPR factor with Φ;
/// no loop closure (the worst case). This is exactly the marginal a batch solve of the graph
/// with those nodes added would give, computed in time linear in the path without touching
/// the graph. Errors on an empty path or a degenerate model.
[[nodiscard]] Result<VirtualOdometryResult> PropagateVirtualOdometry(
    const Pose3& x_r, const Mat6& sigma_r, std::span<const Pose3> path,
    const VirtualOdometryModel& model);

/// The variances of the virtual XYH factor of an edge from `a` to `b` (Ψ scaled).
Vec3 VirtualOdometryVariance(const Pose3& a, const Pose3& b, const VirtualOdometryModel& model);

}  // namespace glossy::slam
