// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "alloc/status.hpp"
#include "geometry/projections.hpp"
#include "geometry/se3.hpp"

namespace glossy::slam {

using geometry::Mat3;
using geometry::Mat6;
using geometry::Pose3;
using geometry::Vec3;
using geometry::Vec6;

/// The factor kinds of Eq. 3, plus the generic SE(3) between-factor of the g2o benchmarks.
enum class FactorType : std::uint8_t {
  kPrior,        ///< ‖p₀ ⊖ x₀‖²_Σ₀: e = [t − t_p; Log(R_pᵀ R)]
  kBetween,      ///< g2o EDGE_SE3:QUAT: e = [t_ab − t̃; 2 vec(q̃⁻¹ q_ab)]
  kOdometryXYH,  ///< ‖U(x_{i−1}, x_i) − u_i‖²_Ψ
  kAbsoluteZPR,  ///< ‖V(x_i) − v_i‖²_Φ
  kLoopXYH,      ///< ‖L(x_i, x_k) − l_ik‖²_Γ
};

/// Residual dimension of a factor kind (6 or 3).
constexpr int FactorDim(FactorType type) {
  return (type == FactorType::kPrior || type == FactorType::kBetween) ? 6 : 3;
}

/// True for factors on one variable.
constexpr bool IsUnary(FactorType type) {
  return type == FactorType::kPrior || type == FactorType::kAbsoluteZPR;
}

/// One factor: kind, variables, measurement and whitening. Trivially copyable; lives in the
/// pose graph's arena.
struct Factor {
  FactorType type = FactorType::kPrior;
  std::uint32_t a = 0;                   ///< First (or only) variable.
  std::uint32_t b = 0;                   ///< Second variable of binary factors.
  Pose3 measured_pose;                   ///< kPrior, kBetween.
  Vec3 measured = Vec3::Zero();          ///< kOdometryXYH, kAbsoluteZPR, kLoopXYH.
  Mat6 sqrt_information = Mat6::Zero();  ///< W with WᵀW = information (top-left dim × dim).

  [[nodiscard]] int dim() const { return FactorDim(type); }
};

/// A factor linearised at the current values: whitened residual W e and Jacobians W ∂e/∂δ
/// with respect to the retraction of a and b (rows beyond dim are zero).
struct Linearization {
  Vec6 error = Vec6::Zero();
  Mat6 J_a = Mat6::Zero();
  Mat6 J_b = Mat6::Zero();
};

/// The upper-triangular W with WᵀW = `information` (dim × dim, top-left of a 6 × 6), or an
/// error when it is not symmetric positive definite or not finite.
[[nodiscard]] Result<Mat6> WhitenerFromInformation(const Mat6& information, int dim);

/// Same from a diagonal covariance (variances; all must be positive).
[[nodiscard]] Result<Mat6> WhitenerFromVariances(const Vec6& variances, int dim);

/// The unwhitened residual of `f` at the values of its variables.
Vec6 Residual(const Factor& f, const Pose3& x_a, const Pose3& x_b);

/// The whitened residual and Jacobians of `f` at the values of its variables.
void Linearize(const Factor& f, const Pose3& x_a, const Pose3& x_b, Linearization* out);

/// eᵀ I e of `f` at the values of its variables.
double FactorChi2(const Factor& f, const Pose3& x_a, const Pose3& x_b);

/// Factor constructors; the covariance arguments are diagonals (variances).
Result<Factor> MakePrior(std::uint32_t var, const Pose3& prior, const Vec6& variances);
Result<Factor> MakeBetween(std::uint32_t a, std::uint32_t b, const Pose3& measured,
                           const Mat6& information);
Result<Factor> MakeOdometryXYH(std::uint32_t a, std::uint32_t b, const Vec3& measured,
                               const Vec3& variances);
Result<Factor> MakeAbsoluteZPR(std::uint32_t var, const Vec3& measured, const Vec3& variances);
Result<Factor> MakeLoopXYH(std::uint32_t a, std::uint32_t b, const Vec3& measured,
                           const Mat3& covariance);

}  // namespace glossy::slam
