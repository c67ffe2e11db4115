// SPDX-License-Identifier: MIT
// Chordal initialisation (PoseGraphSolver::InitializeChordal): rotations from the linear
// relaxation projected onto SO(3), then translations by linear least squares, on the solver's
// ordering and block Cholesky.
#include <Eigen/SVD>
#include <cmath>

#include "slam/solver.hpp"

namespace glossy::slam {

Status PoseGraphSolver::InitializeChordal(PoseGraph& graph) {
  const std::size_t n = graph.num_variables();
  bool anchored = false;
  for (std::uint32_t v = 0; v < n; ++v) anchored = anchored || graph.fixed(v);
  GLOSSY_RETURN_IF_ERROR(Reorder(graph));
  if (!anchored && n > 0) {
    return Status::Error(ErrorCode::kFailedPrecondition,
                         "chordal initialisation needs a fixed variable as anchor");
  }
  // Both stages solve H X = G with 3 × 3 blocks padded to 6 × 6 (identity in the padding).
  auto reset = [&] {
    for (std::size_t p = 0; p < num_free_; ++p) {
      chol_.HDiag(p).setZero();
      chol_.HDiag(p).bottomRightCorner<3, 3>().setIdentity();
      columns_[p].setZero();
    }
    for (std::size_t s = 0; s < chol_.num_blocks(); ++s) chol_.HOff(s).setZero();
  };
  // Adds weight·(J_aᵀJ_a, J_bᵀJ_b, cross) for the residual J_a X_a + J_b X_b + C, where a
  // fixed side's term is moved into the constant C.
  auto add = [&](std::size_t f, const Mat3& Ja, const Mat3& Jb, const Mat3& Xa_known,
                 const Mat3& Xb_known, const Mat3& C0, double weight) {
    const Factor& fac = graph.factor(f);
    const std::int32_t pa = pos_of_var_[fac.a], pb = pos_of_var_[fac.b];
    Mat3 C = C0;
    if (pa < 0) C += Ja * Xa_known;
    if (pb < 0) C += Jb * Xb_known;
    if (pa >= 0) {
      chol_.HDiag(static_cast<std::size_t>(pa)).topLeftCorner<3, 3>() +=
          weight * Ja.transpose() * Ja;
      columns_[static_cast<std::size_t>(pa)].topLeftCorner<3, 3>() -= weight * Ja.transpose() * C;
    }
    if (pb >= 0) {
      chol_.HDiag(static_cast<std::size_t>(pb)).topLeftCorner<3, 3>() +=
          weight * Jb.transpose() * Jb;
      columns_[static_cast<std::size_t>(pb)].topLeftCorner<3, 3>() -= weight * Jb.transpose() * C;
    }
    if (pa >= 0 && pb >= 0) {
      Mat6& H = chol_.HOff(static_cast<std::size_t>(factor_slot_[f]));
      H.topLeftCorner<3, 3>() +=
          weight * (pa > pb ? Mat3(Ja.transpose() * Jb) : Mat3(Jb.transpose() * Ja));
    }
  };
  auto weights = [&](const Factor& f, double* kappa, double* tau) -> Status {
    const Mat6 I = f.sqrt_information.transpose() * f.sqrt_information;
    *tau = 3.0 / I.topLeftCorner<3, 3>().inverse().trace();
    *kappa = 3.0 / (2.0 * I.bottomRightCorner<3, 3>().inverse().trace());
    if (std::isfinite(*tau) && std::isfinite(*kappa) && *tau > 0 && *kappa > 0) {
      return Status::Ok();
    }
    return Status::Error(ErrorCode::kOutOfRange,
                         "chordal initialisation: the weights of the factor between %s and %s "
                         "are not finite (kappa %g, tau %g): its information is out of range",
                         NameOf(f.a).text, NameOf(f.b).text, *kappa, *tau);
  };
  // Factorises and solves one stage; a column that is not positive definite or a solution
  // that is not finite names its variable (the graph keeps its values).
  auto solve_stage = [&](const char* stage) -> Status {
    const Result<std::size_t> r = chol_.Factorize(0, {});
    if (!r.ok()) {
      const std::int64_t column = chol_.failed_column();
      return Status::Error(
          r.status().code(), "chordal initialisation (%s): %s: %s", stage,
          column < 0 ? "?" : NameOf(var_of_pos_[static_cast<std::size_t>(column)]).text,
          r.status().c_str());
    }
    chol_.Solve(columns_.first(num_free_), 0);
    for (std::size_t p = 0; p < num_free_; ++p) {
      if (!columns_[p].topLeftCorner<3, 3>().allFinite()) {
        return Status::Error(ErrorCode::kOutOfRange,
                             "chordal initialisation (%s): the solution for %s is not finite",
                             stage, NameOf(var_of_pos_[p]).text);
      }
    }
    return Status::Ok();
  };
  // Rotations: unknown X_v = R_vᵀ; residual (R_b − R_a R̃)ᵀ = −R̃ᵀ X_a + X_b.
  reset();
  for (std::size_t f = 0; f < graph.num_factors(); ++f) {
    const Factor& fac = graph.factor(f);
    if (fac.type != FactorType::kBetween) continue;
    double kappa, tau;
    GLOSSY_RETURN_IF_ERROR(weights(fac, &kappa, &tau));
    add(f, -fac.measured_pose.R.transpose(), Mat3::Identity(), graph.value(fac.a).R.transpose(),
        graph.value(fac.b).R.transpose(), Mat3::Zero(), kappa);
  }
  GLOSSY_RETURN_IF_ERROR(solve_stage("rotations"));
  for (std::size_t p = 0; p < num_free_; ++p) {
    const Mat3 R = geometry::ProjectToSO3(columns_[p].topLeftCorner<3, 3>().transpose());
    if (!R.allFinite()) {
      return Status::Error(ErrorCode::kOutOfRange,
                           "chordal initialisation: the rotation of %s is not finite",
                           NameOf(var_of_pos_[p]).text);
    }
    columns_[p].topLeftCorner<3, 3>() = R;
  }
  for (std::size_t p = 0; p < num_free_; ++p) {
    Pose3 x = graph.value(var_of_pos_[p]);
    x.R = columns_[p].topLeftCorner<3, 3>();
    graph.set_value(var_of_pos_[p], x);
  }
  // Translations with the rotations fixed: residual t_b − t_a − R_a t̃ (one column used).
  reset();
  for (std::size_t f = 0; f < graph.num_factors(); ++f) {
    const Factor& fac = graph.factor(f);
    if (fac.type != FactorType::kBetween) continue;
    double kappa, tau;
    GLOSSY_RETURN_IF_ERROR(weights(fac, &kappa, &tau));
    Mat3 Ta = Mat3::Zero(), Tb = Mat3::Zero(), C = Mat3::Zero();
    Ta.col(0) = graph.value(fac.a).t;
    Tb.col(0) = graph.value(fac.b).t;
    C.col(0) = -(graph.value(fac.a).R * fac.measured_pose.t);
    add(f, -Mat3::Identity(), Mat3::Identity(), Ta, Tb, C, tau);
  }
  GLOSSY_RETURN_IF_ERROR(solve_stage("translations"));
  for (std::size_t p = 0; p < num_free_; ++p) {
    Pose3 x = graph.value(var_of_pos_[p]);
    x.t = columns_[p].block<3, 1>(0, 0);
    graph.set_value(var_of_pos_[p], x);
  }
  factorized_ = false;
  seen_variables_ = 0;  // the next Update starts with a batch step from these values
  return Status::Ok();
}

}  // namespace glossy::slam
